// Tests that need the shipped weights (models/superncn_v1.pt): matching quality on held-out validation photos and
// a full reconstruction through superncn_colmap_match.
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <regex>

#include "colmap_plugin/image_reader.h"
#include "colmap_plugin/subprocess.h"
#include "matcher/superncn_matcher.h"
#include "tests/test_support.h"
#include "training/augment.h"
#include "training/dataset.h"

namespace superncn {
namespace {

std::string ShippedModel() { return testing::SourceDir() + "/models/superncn_v1.pt"; }

TEST(TrainedModel, MatchesHeldOutPhotosAgainstTheirWarps) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos");
  ASSERT_TRUE(std::filesystem::exists(ShippedModel())) << ShippedModel() << " is missing";
  // The trainer's own held-out draw (seed 42, 10 %): never trained on.
  const auto validation = ValidationSplit(ListImageNames(photos), 0.1, 42);
  ASSERT_GE(validation.size(), 5u);
  SuperNCNMatcherOptions o;
  o.max_image_size = 640;
  SuperNCNMatcher matcher(o, ShippedModel(), false);
  std::mt19937 rng(11);
  HomographyOptions mild;  // the warps of the training distribution
  for (int i = 0; i < 5; ++i) {
    cv::Mat a = cv::imread(photos + "/" + validation[i], cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(a.empty());
    const double s = std::min(1.0, 640.0 / std::max(a.cols, a.rows));
    cv::resize(a, a, cv::Size(), s, s, cv::INTER_AREA);
    const cv::Matx33d H = RandomHomography(&rng, a.cols, a.rows, mild);
    cv::Mat b;
    cv::warpPerspective(a, b, H, a.size());
    const auto fa = matcher.Extract(a), fb = matcher.Extract(b);
    const auto m = matcher.Match(fa, fb);
    int correct = 0;
    for (const auto& [ia, ib] : m.matches) {
      const cv::Vec3d q = H * cv::Vec3d(fa.keypoints[2 * ia] - 0.5, fa.keypoints[2 * ia + 1] - 0.5, 1);
      correct += std::hypot(q[0] / q[2] + 0.5 - fb.keypoints[2 * ib], q[1] / q[2] + 0.5 - fb.keypoints[2 * ib + 1]) < 3;
    }
    std::cerr << validation[i] << ": " << m.matches.size() << " matches, " << correct << " within 3 px\n";
    EXPECT_GE(m.matches.size(), 200u) << validation[i];
    EXPECT_GE(correct, 0.6 * m.matches.size()) << validation[i];
  }
}

TEST(TrainedModel, ReconstructsSacreCoeurThroughTheMatchCommand) {
  SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
  ASSERT_TRUE(std::filesystem::exists(ShippedModel())) << ShippedModel() << " is missing";
  testing::TempDir dir;
  const ProcessResult r = RunProcess({testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match", "--database_path",
                                      dir.File("db.db"), "--image_path", images, "--weights", ShippedModel(),
                                      "--max_image_size", "640", "--reconstruct", "--output_path", dir.File("sparse")});
  ASSERT_EQ(r.exit_code, 0) << r.Tail(30);
  std::cerr << r.Tail(12);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(registered images:\s+(\d+) / (\d+))")));
  EXPECT_GE(std::stoi(m[1]), 8);
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(mean reproj. error:\s+([0-9.]+))")));
  EXPECT_LT(std::stod(m[1]), 2.0);
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(mean track length:\s+([0-9.]+))")));
  EXPECT_GT(std::stod(m[1]), 2.5);
}

}  // namespace
}  // namespace superncn
