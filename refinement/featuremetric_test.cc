#include "refinement/featuremetric.h"

#include <gtest/gtest.h>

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
