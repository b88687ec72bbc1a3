#include "colmap_plugin/feature_adjustment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "tests/test_support.h"

namespace superncn {
namespace {

// A real photo and its copy translated by a known sub-pixel offset t (B(x) = A(x - t)): A's keypoint p is at p + t
// in B. B's keypoints start up to 1.5 px off per axis (median 0.8 px); refined on the shipped model's dense features
// they must land on p + t: on the full-resolution block (stride 1) within 0.3 px (median), on the default half-
// resolution block within 0.4 px (its max-pool is not equivariant to sub-pixel shifts); 90 % within 0.6 px. A's
// keypoints (the references: they score higher) stay.
class RefineKeypointsOnAShiftedPhoto : public ::testing::TestWithParam<std::pair<int, double>> {};

TEST_P(RefineKeypointsOnAShiftedPhoto, RecoversTheKnownSubpixelTranslation) {
  const auto [stride, median_bound] = GetParam();
  SUPERNCN_REQUIRE_SHARED_DATA(photo, "train/photos/debian/skimage/gravel.jpg");
  ASSERT_FALSE(DefaultWeightsPath().empty()) << "models/" << kDefaultModelFile << " is missing";
  const cv::Mat full = cv::imread(photo, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(full.empty());
  const cv::Mat a = full(cv::Rect(0, 0, std::min(full.cols, 320), std::min(full.rows, 240))).clone();
  ASSERT_EQ(a.cols, 320);
  ASSERT_EQ(a.rows, 240);
  const double tx = 1.37, ty = -0.62;
  cv::Mat b;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, tx, 0, 1, ty);
  cv::warpAffine(a, b, shift, a.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
  SuperNCNMatcherOptions o;
  o.max_image_size = 320;  // the network sees both at their size: network and image pixels coincide
  o.keypoint_adaptation_warps = 0;
  SuperNCNMatcher matcher(o, DefaultWeightsPath(), false);
  const FeatureArrays fa = SuperNCNMatcher::ToArrays(matcher.Extract(a));
  FeatureArrays fb = fa;
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> noise(-1.5f, 1.5f);
  PairKeypointMatches pair{0, 1, {}};
  std::vector<float> truth;
  for (int k = 0; k < fa.num_network_keypoints(); ++k) {
    const float x = fa.network_xy[2 * k], y = fa.network_xy[2 * k + 1];
    if (x < 12 || y < 12 || x > a.cols - 12 || y > a.rows - 12) continue;  // away from the reflected border
    pair.matches.emplace_back(k, k);
    truth.push_back(static_cast<float>(x + tx));
    truth.push_back(static_cast<float>(y + ty));
    fb.network_xy[2 * k] = truth[truth.size() - 2] + noise(rng);
    fb.network_xy[2 * k + 1] = truth.back() + noise(rng);
    fb.scores[k] = 0.5f * fa.scores[k];
  }
  ASSERT_GT(pair.matches.size(), 100u);
  // SIFT's keypoints (after the network's in the list) are matched too, and must come out as they went in.
  const auto num_network = static_cast<uint32_t>(fa.num_network_keypoints());
  ASSERT_GT(fa.scores.size(), num_network + 10);
  PairKeypointMatches with_sift = pair;
  for (uint32_t k = num_network; k < fa.scores.size(); ++k) with_sift.matches.emplace_back(k, k);
  std::vector<FeatureArrays> features = {fa, fb};
  KeypointAdjustmentOptions options;
  options.feature_stride = stride;
  const cv::Mat* images[2] = {&a, &b};
  const KeypointAdjustmentSummary summary = AdjustTrackedKeypoints(
      options, {with_sift}, {1, 1},
      [&](int i) { return matcher.ExtractDenseFeatures(*images[i], 1, options.feature_stride); }, &features);
  EXPECT_EQ(summary.num_refined, static_cast<int>(pair.matches.size()));
  EXPECT_EQ(features[0].network_xy, fa.network_xy);
  EXPECT_EQ(std::vector<float>(features[1].keypoints.begin() + 2 * num_network, features[1].keypoints.end()),
            std::vector<float>(fb.keypoints.begin() + 2 * num_network, fb.keypoints.end()));
  std::vector<double> errors;
  for (size_t m = 0; m < pair.matches.size(); ++m) {
    const int k = static_cast<int>(pair.matches[m].second);
    errors.push_back(
        std::hypot(features[1].network_xy[2 * k] - truth[2 * m], features[1].network_xy[2 * k + 1] - truth[2 * m + 1]));
    // COLMAP's keypoint follows the network position (scale 1: + 0.5).
    EXPECT_NEAR(features[1].keypoints[2 * k], features[1].network_xy[2 * k] + 0.5f, 1e-3);
  }
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2], p90 = errors[errors.size() * 9 / 10];
  EXPECT_LT(median, median_bound) << "90th percentile " << p90;
  EXPECT_LT(p90, 0.6) << "median " << median;

  // A's features sampled at extraction, from its one encoder pass: A (references only) needs no map, and B's
  // keypoints land where the two maps put them. Features sampled at another stride are not used.
  DenseFeatures dense_a;
  const FeatureArrays fa_again = SuperNCNMatcher::ToArrays(matcher.Extract(a, 1, stride, &dense_a));
  ASSERT_EQ(fa_again.network_xy, fa.network_xy);
  const RefinementSamples samples_a = RefinementSamplesOf(dense_a, fa, options);
  const KeypointFeatures& sampled_a = samples_a.keypoint_features;
  ASSERT_EQ(samples_a.patches.size(), fa.cell.size());
  // The same samples from the map alone (without windows) and from the refine stage's own encoder pass.
  KeypointAdjustmentOptions without_patches = options;
  without_patches.store_patches = false;
  const RefinementSamples map_only = RefinementSamplesOf(dense_a, fa, without_patches);
  EXPECT_TRUE(map_only.patches.empty());
  EXPECT_EQ(sampled_a.values, map_only.keypoint_features.values);
  EXPECT_EQ(sampled_a.values,
            RefinementSamplesOf(matcher.ExtractDenseFeatures(a, 1, options.feature_stride), fa, options)
                .keypoint_features.values);
  // B's windows stored at its extraction: the same refinement without any map.
  DenseFeatures dense_b;
  SuperNCNMatcher::ToArrays(matcher.Extract(b, 1, stride, &dense_b));
  const RefinementSamples samples_b = RefinementSamplesOf(dense_b, fb, options);
  {
    std::vector<FeatureArrays> from_windows = {fa, fb};
    AdjustTrackedKeypoints(
        options, {with_sift}, {1, 1}, [&](int) -> DenseFeatures { throw std::logic_error("no map needed"); },
        &from_windows, {}, {}, [&](int i) { return i == 0 ? sampled_a : samples_b.keypoint_features; }, nullptr,
        [&](int i) { return i == 0 ? samples_a.patches : samples_b.patches; });
    EXPECT_EQ(from_windows[1].network_xy, features[1].network_xy);
  }
  for (const int sampled_stride : {stride, 4}) {
    std::vector<FeatureArrays> again = {fa, fb};
    std::vector<int> maps;
    AdjustTrackedKeypoints(
        options, {with_sift}, {1, 1},
        [&](int i) {
          maps.push_back(i);
          return matcher.ExtractDenseFeatures(*images[i], 1, options.feature_stride);
        },
        &again, {}, {},
        [&](int i) {
          if (i != 0) return KeypointFeatures{};
          KeypointFeatures f = sampled_a;
          f.stride = sampled_stride;
          return f;
        });
    EXPECT_EQ(again[1].network_xy, features[1].network_xy) << "sampled at stride " << sampled_stride;
    EXPECT_EQ(maps, (sampled_stride == stride ? std::vector<int>{1} : std::vector<int>{0, 1}));
  }
  dense_a.width -= 1;
  EXPECT_THROW(RefinementSamplesOf(dense_a, fa, options), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Strides, RefineKeypointsOnAShiftedPhoto,
                         ::testing::Values(std::make_pair(1, 0.3), std::make_pair(2, 0.4)));

}  // namespace
}  // namespace superncn
