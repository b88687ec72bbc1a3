#include "matcher/sift_features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_support.h"

namespace superncn {
namespace {

// A photo and the same photo turned by 90 degrees and shrunk to 40 %: the scale change and in-plane rotation that
// the network's consensus loses (magsac_pairs' booksh is 2.9x and 92 degrees).
struct TurnedPair {
  cv::Mat a, b;
  double sx = 0, sy = 0;  // the shrink of each axis
  // Where a's pixel centre (x, y) lies in b (centres at integers).
  cv::Point2d Map(double x, double y) const {
    const double xs = (x + 0.5) * sx - 0.5, ys = (y + 0.5) * sy - 0.5;  // resize
    return {b.cols - 1 - ys, xs};                                       // then a clockwise quarter turn
  }
};

TurnedPair TurnAndShrink(const cv::Mat& photo) {
  TurnedPair p;
  p.a = photo;
  cv::Mat small;
  cv::resize(photo, small, cv::Size(), 0.4, 0.4, cv::INTER_AREA);
  p.sx = static_cast<double>(small.cols) / photo.cols;
  p.sy = static_cast<double>(small.rows) / photo.rows;
  cv::rotate(small, p.b, cv::ROTATE_90_CLOCKWISE);
  return p;
}

TEST(SiftFeatures, RootSiftBytesAreUnitRowsAtColmapsScale) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  const cv::Mat gray = cv::imread(photos + "/astronaut.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gray.empty());
  const SiftKeypoints k = DetectSift(gray, 500);
  ASSERT_EQ(k.size(), 500);  // a 512 px photo has more; the strongest are kept, exactly max_features
  ASSERT_EQ(k.xy.size(), 1000u);
  ASSERT_EQ(k.descriptors.size(), 500u * kSiftDimension);
  for (int i = 0; i < k.size(); i += 50) {
    double norm2 = 0;
    for (int j = 0; j < kSiftDimension; ++j) norm2 += std::pow(k.descriptors[i * kSiftDimension + j] / 512.0, 2);
    EXPECT_NEAR(norm2, 1.0, 0.02) << i;  // RootSIFT of an L1-normalised descriptor has unit L2 norm
    EXPECT_GE(k.xy[2 * i], 0);
    EXPECT_LT(k.xy[2 * i], gray.cols);
  }
  EXPECT_THROW(DetectSift(gray, 0), std::invalid_argument);
  EXPECT_THROW(DetectSift(cv::Mat(10, 10, CV_32F), 10), std::invalid_argument);
}

TEST(SiftFeatures, MatchesSurviveATurnAndAScaleChange) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  const cv::Mat gray = cv::imread(photos + "/astronaut.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gray.empty());
  const TurnedPair p = TurnAndShrink(gray);
  const SiftKeypoints ka = DetectSift(p.a, 2000), kb = DetectSift(p.b, 2000);
  std::vector<float> scores;
  const auto matches = MatchSiftDescriptors(ka.descriptors, kb.descriptors, 0.8f, &scores);
  ASSERT_EQ(scores.size(), matches.size());
  int correct = 0;
  for (const auto& [i, j] : matches) {
    const cv::Point2d x = p.Map(ka.xy[2 * i], ka.xy[2 * i + 1]);
    correct += std::hypot(x.x - kb.xy[2 * j], x.y - kb.xy[2 * j + 1]) < 2.0;
  }
  EXPECT_GE(correct, 100);
  EXPECT_GE(correct, 0.9 * matches.size()) << correct << " of " << matches.size();
  for (const float s : scores) {
    EXPECT_GT(s, 0.0f);
    EXPECT_LE(s, 1.0001f);
  }
}

TEST(SiftFeatures, MatchingIsMutualAndTheRatioTestRemovesAmbiguity) {
  // Two identical descriptors in b: neither is distinctive for a's copy, so the ratio test drops the match; a
  // distinctive one passes; a strict ratio of 1 keeps nothing that has a tie.
  std::vector<uint8_t> a(2 * kSiftDimension, 0), b(3 * kSiftDimension, 0);
  for (int j = 0; j < 64; ++j) a[j] = b[j] = b[kSiftDimension + j] = 40;
  for (int j = 64; j < 128; ++j) a[kSiftDimension + j] = b[2 * kSiftDimension + j] = 40;
  const auto matches = MatchSiftDescriptors(a, b, 0.8f, nullptr);
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0], std::make_pair(1u, 2u));
  EXPECT_TRUE(MatchSiftDescriptors({}, b, 0.8f, nullptr).empty());
  EXPECT_THROW(MatchSiftDescriptors(a, std::vector<uint8_t>(5), 0.8f, nullptr), std::invalid_argument);
  EXPECT_THROW(MatchSiftDescriptors(a, b, 0.0f, nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
