#include "matcher/superncn_matcher.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

namespace superncn {
namespace {

cv::Mat Textured(int w, int h) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(80));
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> x(0, w - 1), y(0, h - 1), c(0, 255);
  for (int i = 0; i < 80; ++i) cv::circle(img, {x(rng), y(rng)}, 5, cv::Scalar(c(rng)), cv::FILLED);
  return img;
}

TEST(SuperNCNMatcher, RefusesAnUntrainedModelUnlessAllowed) {
  EXPECT_THROW(SuperNCNMatcher(SuperNCNMatcherOptions{}, "", false), std::invalid_argument);
  SuperNCNMatcherOptions bad;
  bad.max_image_size = 10;
  EXPECT_THROW(SuperNCNMatcher(bad, "", true), std::invalid_argument);
}

TEST(SuperNCNMatcher, ExtractsAFixedKeypointSetInColmapCoordinatesAndMatchesOneToOne) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  SuperNCNMatcher matcher(o, "", true);
  const cv::Mat img = Textured(200, 150);
  const ExtractedFeatures a = matcher.Extract(img), again = matcher.Extract(img);
  EXPECT_EQ(a.transform.net_width, 160);
  EXPECT_EQ(a.transform.net_height, 128);
  EXPECT_EQ(a.num_keypoints(), 4 * 10 * 8);
  EXPECT_EQ(a.keypoints, again.keypoints);  // deterministic: the same for every pair
  for (int i = 0; i < a.num_keypoints(); ++i) {
    EXPECT_GE(a.keypoints[2 * i], 0);
    EXPECT_LE(a.keypoints[2 * i], 200);
    EXPECT_GE(a.keypoints[2 * i + 1], 0);
    EXPECT_LE(a.keypoints[2 * i + 1], 150);
  }
  const MatchedKeypoints m = matcher.Match(a, again);
  EXPECT_GT(m.num_cell_matches, 0);
  std::set<uint32_t> used_a, used_b;
  for (const auto& [ia, ib] : m.matches) {
    EXPECT_TRUE(used_a.insert(ia).second);
    EXPECT_TRUE(used_b.insert(ib).second);
    EXPECT_LT(ia, static_cast<uint32_t>(a.num_keypoints()));
  }
  EXPECT_GT(matcher.stage_times().encoder, 0);
}

TEST(SuperNCNMatcher, MutualNearestAblationMatchesAnImageToItselfAtTheSameKeypoints) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  SuperNCNMatcher matcher(o, "", true);
  cv::Mat noise(150, 200, CV_8UC1);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.5);
  const ExtractedFeatures a = matcher.Extract(noise);
  const MatchedKeypoints m = matcher.MatchMutualNearest(a, a);
  // Every descriptor of a noise image is distinct, so each keypoint's mutual nearest neighbour is itself.
  EXPECT_GT(m.matches.size(), static_cast<size_t>(a.num_keypoints() * 9 / 10));
  for (const auto& [ia, ib] : m.matches) EXPECT_EQ(ia, ib);
}

}  // namespace
}  // namespace superncn
