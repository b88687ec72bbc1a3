#include "refinement/featuremetric.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "refinement/smooth_field_test_util.h"

namespace superncn {
namespace {

using testing::SmoothField;

TEST(Featuremetric, RecoversKnownSubpixelOffsets) {
  // B's features at x are A's at x + t: A's keypoint p corresponds to p - t in B. B's keypoints start up to 2.5 px
  // off and must land within 0.3 px.
  const SmoothField field(7);
  const double tx = 1.3, ty = -0.7;
  const DenseFeatureMap a = field.Map(64, 48, 4, 0, 0), b = field.Map(64, 48, 4, tx, ty);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> position(40, 200), noise(-2.5, 2.5);
  std::vector<float> start, truth, references;
  for (int k = 0; k < 40; ++k) {
    const double x = position(rng), y = position(rng) * 0.7;
    const std::vector<float> f = SampleFeature(a, x, y);
    references.insert(references.end(), f.begin(), f.end());
    truth.push_back(static_cast<float>(x - tx));
    truth.push_back(static_cast<float>(y - ty));
    start.push_back(static_cast<float>(x - tx + noise(rng)));
    start.push_back(static_cast<float>(y - ty + noise(rng)));
  }
  FeaturemetricOptions options;
  options.max_shift = 4;
  const std::vector<float> refined = AdjustTowardsReferences(b, start, references, options);
  for (size_t k = 0; k < truth.size() / 2; ++k) {
    EXPECT_NEAR(refined[2 * k], truth[2 * k], 0.3) << "keypoint " << k;
    EXPECT_NEAR(refined[2 * k + 1], truth[2 * k + 1], 0.3) << "keypoint " << k;
  }
}

TEST(Featuremetric, NeverMovesFurtherThanTheBound) {
  // A reference from far away pulls each keypoint; the box bound holds it.
  const SmoothField field(11);
  const DenseFeatureMap map = field.Map(32, 32, 4, 0, 0);
  const std::vector<float> reference = SampleFeature(map, 100, 100);
  FeaturemetricOptions options;
  options.max_shift = 2;
  const std::vector<float> start = {40, 40, 60, 80};
  std::vector<float> references = reference;
  references.insert(references.end(), reference.begin(), reference.end());
  const std::vector<float> refined = AdjustTowardsReferences(map, start, references, options);
  for (size_t i = 0; i < start.size(); ++i) EXPECT_LE(std::abs(refined[i] - start[i]), 2.0f + 1e-4f);
}

TEST(Featuremetric, NeverLeavesTheImage) {
  // Keypoints on the edges pulled outwards stay inside: network pixel edges -0.5 and 32 * 4 - 0.5.
  const testing::SmoothField field(13);
  const DenseFeatureMap map = field.Map(32, 32, 4, 0, 0);
  const std::vector<float> start = {-0.4f, 60, 127.4f, 60, 60, -0.4f, 60, 127.4f};
  std::vector<float> references;
  for (const auto& [x, y] : std::vector<std::pair<double, double>>{{-8, 60}, {136, 60}, {60, -8}, {60, 136}}) {
    const std::vector<float> f = SampleFeature(map, x, y);
    references.insert(references.end(), f.begin(), f.end());
  }
  const std::vector<float> refined = AdjustTowardsReferences(map, start, references, FeaturemetricOptions{});
  for (const float v : refined) {
    EXPECT_GT(v, -0.5f);
    EXPECT_LT(v, 127.5f);
  }
}

TEST(Featuremetric, AKeypointOnItsReferenceStaysThere) {
  // Zero residual: the robust cost's scale at 0 must not turn into NaN and move the keypoint.
  const SmoothField field(5);
  const DenseFeatureMap map = field.Map(32, 32, 2, 0, 0);
  const std::vector<float> start = {30.3f, 20.7f};
  const std::vector<float> refined = AdjustTowardsReferences(map, start, SampleFeature(map, 30.3, 20.7), {});
  EXPECT_NEAR(refined[0], start[0], 1e-3);
  EXPECT_NEAR(refined[1], start[1], 1e-3);
}

TEST(Featuremetric, WindowsGiveTheMapsOwnSamplesAndRefinement) {
  // A map at half precision (as the features file stores it) and its windows around keypoints inside, on the edges
  // and in the corners: every sample within a keypoint's box is the map's, bit for bit, and so is the refinement.
  const SmoothField field(17);
  for (const int stride : {1, 2, 4, 8}) {
    DenseFeatureMap map = field.Map(24, 20, stride, 0, 0);
    RoundToHalfPrecision(&map);
    const double w = 24.0 * stride, h = 20.0 * stride;
    const std::vector<float> xy = {10.3f,
                                   9.7f,
                                   -0.4f,
                                   5.0f,
                                   static_cast<float>(w - 0.6),
                                   static_cast<float>(h - 0.6),
                                   static_cast<float>(w / 2),
                                   -0.3f,
                                   3.0f,
                                   static_cast<float>(h - 1.2)};
    const double max_shift = 2.0;
    const KeypointPatches windows = CutKeypointPatches(map, xy, max_shift);
    ASSERT_NO_THROW(windows.Check("windows", xy.size() / 2));
    EXPECT_LE(windows.window_width, static_cast<int>(std::ceil(2 * max_shift / stride)) + 4);
    for (size_t k = 0; k < xy.size() / 2; ++k) {
      for (const double dx : {-2.0, -1.3, 0.0, 0.7, 2.0}) {
        for (const double dy : {-2.0, -0.4, 0.0, 1.9}) {
          const double x = std::clamp(xy[2 * k] + dx, -0.5, w - 0.5), y = std::clamp(xy[2 * k + 1] + dy, -0.5, h - 0.5);
          ASSERT_EQ(SamplePatchFeature(windows, k, x, y), SampleFeature(map, x, y))
              << "stride " << stride << " keypoint " << k << " at " << x << ", " << y;
        }
      }
    }
    // References from elsewhere pull the keypoints: the same refinement from the windows as from the map.
    std::vector<float> references;
    for (size_t k = 0; k < xy.size() / 2; ++k) {
      const std::vector<float> f = SampleFeature(map, xy[2 * k] + 1.1, xy[2 * k + 1] - 0.8);
      references.insert(references.end(), f.begin(), f.end());
    }
    FeaturemetricOptions options;
    options.num_threads = 1;
    const std::vector<float> from_windows = AdjustTowardsReferences(windows, xy, references, options);
    EXPECT_EQ(from_windows, AdjustTowardsReferences(map, xy, references, options)) << "stride " << stride;
    EXPECT_NE(from_windows, xy);
    // A subset's windows refine it alone the same way.
    const KeypointPatches two = SelectKeypointPatches(windows, {3, 0});
    const std::vector<float> xy_two = {xy[6], xy[7], xy[0], xy[1]};
    const std::vector<float> refs_two(references.begin() + 3 * map.channels, references.begin() + 4 * map.channels);
    std::vector<float> refs = refs_two;
    refs.insert(refs.end(), references.begin(), references.begin() + map.channels);
    EXPECT_EQ(AdjustTowardsReferences(two, xy_two, refs, options),
              (std::vector<float>{from_windows[6], from_windows[7], from_windows[0], from_windows[1]}));
    // Windows cut for a smaller box, or around other positions, do not cover the solve: refused.
    options.max_shift = 3;
    EXPECT_THROW(AdjustTowardsReferences(windows, xy, references, options), std::invalid_argument);
    options.max_shift = 2;
    std::vector<float> elsewhere = xy;
    elsewhere[0] += 6 * stride;
    EXPECT_THROW(AdjustTowardsReferences(windows, elsewhere, references, options), std::invalid_argument);
    EXPECT_THROW(SelectKeypointPatches(windows, {5}), std::out_of_range);
  }
}

TEST(Featuremetric, RefusesWindowsThatDoNotFit) {
  const SmoothField field(3);
  const DenseFeatureMap map = field.Map(16, 16, 2, 0, 0);
  const std::vector<float> xy = {10, 10, 20, 12};
  KeypointPatches windows = CutKeypointPatches(map, xy, 2.0);
  EXPECT_TRUE(windows.Cover(2, 2.0));
  EXPECT_TRUE(windows.Cover(2, 1.0));
  EXPECT_FALSE(windows.Cover(2, 2.5));
  EXPECT_FALSE(windows.Cover(4, 2.0));
  EXPECT_FALSE(KeypointPatches{}.Cover(2, 2.0));
  EXPECT_THROW(windows.Check("w", 3), std::invalid_argument);
  KeypointPatches outside = windows;
  outside.origins[0] = 15;
  EXPECT_THROW(outside.Check("w", 2), std::invalid_argument);
  KeypointPatches short_values = windows;
  short_values.half_values.pop_back();
  EXPECT_THROW(short_values.Check("w", 2), std::invalid_argument);
  EXPECT_THROW(CutKeypointPatches(map, {1, 2, 3}, 2.0), std::invalid_argument);
  EXPECT_THROW(CutKeypointPatches(map, xy, 0.0), std::invalid_argument);
}

TEST(Featuremetric, RefusesBadInput) {
  const SmoothField field(1);
  DenseFeatureMap map = field.Map(8, 8, 4, 0, 0);
  FeaturemetricOptions options;
  EXPECT_THROW(AdjustTowardsReferences(map, {1, 2}, {}, options), std::invalid_argument);
  options.max_shift = 0;
  EXPECT_THROW(options.Check(), std::invalid_argument);
  map.data.pop_back();
  EXPECT_THROW(SampleFeature(map, 1, 1), std::invalid_argument);
  map.channels = 64;
  EXPECT_THROW(map.Check("map"), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
