#include "util/files.h"

#include <gtest/gtest.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace superncn {
namespace {

std::string Contents(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class LinkWholeFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("superncn_files_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string File(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(LinkWholeFileTest, MovesTheWholeFileIntoPlaceAndRemovesTheOther) {
  const std::string path = File("x.h5"), whole = CreatingPathOf(path);
  EXPECT_EQ(whole, path + ".creating");
  std::ofstream(whole) << "whole";
  EXPECT_EQ(LinkWholeFileIntoPlace(whole, path), 0);
  EXPECT_EQ(Contents(path), "whole");
  EXPECT_FALSE(std::filesystem::exists(whole));
}

TEST_F(LinkWholeFileTest, NeverReplacesAFileThatAppeared) {
  const std::string path = File("x.h5"), whole = CreatingPathOf(path);
  std::ofstream(path) << "first";
  std::ofstream(whole) << "second";
  EXPECT_EQ(LinkWholeFileIntoPlace(whole, path), EEXIST);
  EXPECT_EQ(Contents(path), "first");
  EXPECT_FALSE(std::filesystem::exists(whole));
}

TEST_F(LinkWholeFileTest, AMissingFileIsAnError) {
  EXPECT_EQ(LinkWholeFileIntoPlace(File("none.creating"), File("none")), ENOENT);
  EXPECT_FALSE(std::filesystem::exists(File("none")));
}

}  // namespace
}  // namespace superncn
