// Runs the README's example (examples/run_example.sh) on its own synthetic data and checks the reconstruction.
#include <gtest/gtest.h>

#include <regex>

#include "colmap_plugin/subprocess.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

TEST(Example, ReconstructsTheSyntheticDayNightScene) {
  testing::TempDir dir;
  const ProcessResult r =
      RunProcess({"bash", testing::SourceDir() + "/examples/run_example.sh", testing::BinaryDir(), dir.path()});
  ASSERT_EQ(r.exit_code, 0) << r.Tail(40);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(registered images:\s+(\d+) / (\d+))"))) << r.Tail(40);
  std::cerr << r.Tail(8);
  EXPECT_EQ(std::stoi(m[2]), 10);
  EXPECT_GE(std::stoi(m[1]), 9);
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(mean reproj. error:\s+([0-9.]+))")));
  EXPECT_LT(std::stod(m[1]), 1.5);
}

}  // namespace
}  // namespace superncn
