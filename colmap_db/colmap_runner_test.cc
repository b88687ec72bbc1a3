#include "colmap_db/colmap_runner.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "tests/test_support.h"

namespace superncn {
namespace {

bool Has(const std::vector<std::string>& args, const std::string& flag) {
  return std::find(args.begin(), args.end(), flag) != args.end();
}

TEST(ColmapRunner, ParsesTheVersionLine) {
  const auto v = ParseColmapVersion("COLMAP 3.8 -- Structure-from-Motion and Multi-View Stereo\n(Commit ...)");
  EXPECT_EQ(v.major, 3);
  EXPECT_EQ(v.minor, 8);
  EXPECT_EQ(ParseColmapVersion("COLMAP 3.13.0.dev0 -- Structure").minor, 13);
  EXPECT_THROW(ParseColmapVersion("Usage: something else"), std::runtime_error);
}

TEST(ColmapRunner, UsesTheOptionNamesOfEachRelease) {
  const VerificationOptions o;
  const auto v38 = VerificationArgs({3, 8}, "db", "pairs", o);
  EXPECT_TRUE(Has(v38, "--SiftMatching.use_gpu"));
  EXPECT_TRUE(Has(v38, "--SiftMatching.min_num_inliers"));
  const auto v311 = VerificationArgs({3, 11}, "db", "pairs", o);
  EXPECT_TRUE(Has(v311, "--SiftMatching.use_gpu"));
  EXPECT_TRUE(Has(v311, "--TwoViewGeometry.min_num_inliers"));
  const auto v313 = VerificationArgs({3, 13}, "db", "pairs", o);
  EXPECT_TRUE(Has(v313, "--FeatureMatching.use_gpu"));
  EXPECT_TRUE(Has(v313, "--TwoViewGeometry.max_error"));
  EXPECT_FALSE(Has(v313, "--SiftMatching.use_gpu"));
}

TEST(ColmapRunner, FindsTheRealBinaryAndReadsItsVersion) {
  const ColmapRunner colmap;
  EXPECT_GE(colmap.version().major, 3);
  EXPECT_THROW(ColmapRunner("/nonexistent/colmap"), std::runtime_error);
}

TEST(ColmapRunner, ReportsColmapErrorsWithItsOutput) {
  const ColmapRunner colmap;
  testing::TempDir dir;
  try {
    colmap.Analyze(dir.File("no_model"));
    ADD_FAILURE() << "model_analyzer on a missing model succeeded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("model_analyzer"), std::string::npos) << e.what();
  }
}

TEST(ColmapRunner, ParsesModelAnalyzerOutput) {
  const std::string out =
      "I1214 01:02:03.000 model.cc:10] Cameras: 10\nImages: 10\nRegistered images: 9\nPoints: 2345\n"
      "Observations: 9000\nMean track length: 3.837953\nMean observations per image: 1000\n"
      "Mean reprojection error: 0.612px\n";
  const auto s = ParseModelAnalyzerOutput(out);
  EXPECT_EQ(s.num_registered_images, 9);
  EXPECT_EQ(s.num_points, 2345);
  EXPECT_NEAR(s.mean_track_length, 3.837953, 1e-9);
  EXPECT_NEAR(s.mean_reprojection_error, 0.612, 1e-9);
  EXPECT_THROW(ParseModelAnalyzerOutput("nothing"), std::runtime_error);
}

}  // namespace
}  // namespace superncn
