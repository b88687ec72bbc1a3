// Runs the README's example (examples/run_example.sh) on its own synthetic data and checks both reconstructions:
// SuperNCN through superncn_colmap_match (the shipped model) and OpenCV SIFT through superncn_import.
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include "matcher/superncn_matcher.h"
#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

TEST(Example, ReconstructsTheSyntheticDayNightScene) {
  ASSERT_TRUE(std::filesystem::exists(testing::SourceDir() + "/models/" + kDefaultModelFile));
  testing::TempDir dir;
  const ProcessResult r =
      RunProcess({"bash", testing::SourceDir() + "/examples/run_example.sh", testing::BinaryDir(), dir.path()});
  ASSERT_EQ(r.exit_code, 0) << r.Tail(40);
  std::cerr << r.Tail(30);
  const std::regex registered(R"(registered images:\s+(\d+) / (\d+))"), error(R"(mean reproj. error:\s+([0-9.]+))");
  std::vector<int> counts;
  for (auto it = std::sregex_iterator(r.output.begin(), r.output.end(), registered); it != std::sregex_iterator();
       ++it) {
    EXPECT_EQ(std::stoi((*it)[2]), 10);
    counts.push_back(std::stoi((*it)[1]));
  }
  ASSERT_EQ(counts.size(), 2u) << r.Tail(40);  // SuperNCN, then SIFT
  EXPECT_GE(counts[0], 8) << "SuperNCN";
  EXPECT_GE(counts[1], 9) << "SIFT";
  for (auto it = std::sregex_iterator(r.output.begin(), r.output.end(), error); it != std::sregex_iterator(); ++it) {
    EXPECT_LT(std::stod((*it)[1]), 1.5);
  }
}

}  // namespace
}  // namespace superncn
