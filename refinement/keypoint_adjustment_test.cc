#include "refinement/keypoint_adjustment.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "refinement/smooth_field_test_util.h"

namespace superncn {
namespace {

TEST(AdjustKeypoints, MovesEveryObservationOntoItsReference) {
  // Three views of one smooth field, translated by t_i; keypoint k sits at p_k - t_i in view i, views 1 and 2 up to
  // 2 px off. View 0 scores highest, so it holds the references and stays; the others land within 0.3 px.
  const testing::SmoothField field(5);
  const std::vector<std::pair<double, double>> t = {{0, 0}, {1.6, -0.4}, {-0.9, 2.2}};
  std::vector<DenseFeatureMap> maps;
  for (const auto& [tx, ty] : t) maps.push_back(field.Map(64, 48, 4, tx, ty));
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> px(30, 220), py(30, 160), noise(-2, 2);
  KeypointAdjustmentInput input;
  input.network_xy.resize(3);
  input.scores.resize(3);
  std::vector<std::vector<float>> truth(3);
  const int n = 25;
  for (int k = 0; k < n; ++k) {
    const double x = px(rng), y = py(rng);
    for (int i = 0; i < 3; ++i) {
      truth[i].push_back(static_cast<float>(x - t[i].first));
      truth[i].push_back(static_cast<float>(y - t[i].second));
      input.network_xy[i].push_back(truth[i][2 * k] + (i ? static_cast<float>(noise(rng)) : 0.f));
      input.network_xy[i].push_back(truth[i][2 * k + 1] + (i ? static_cast<float>(noise(rng)) : 0.f));
      input.scores[i].push_back(i == 0 ? 0.9f : 0.5f);
    }
  }
  for (const auto& [a, b] : std::vector<std::pair<int, int>>{{0, 1}, {1, 2}, {0, 2}}) {
    PairKeypointMatches p{a, b, {}};
    for (int k = 0; k < n; ++k) p.matches.emplace_back(k, k);
    input.pairs.push_back(p);
  }
  std::map<int, int> calls;
  KeypointAdjustmentSummary summary;
  const auto refined = AdjustKeypoints(
      input,
      [&](int i) {
        ++calls[i];
        return maps[i];
      },
      FeaturemetricOptions{}, &summary);
  EXPECT_EQ(summary.num_tracks, n);
  EXPECT_EQ(summary.num_refined, 2 * n);
  EXPECT_EQ(refined[0], input.network_xy[0]);
  for (int i = 1; i < 3; ++i) {
    for (size_t c = 0; c < truth[i].size(); ++c) EXPECT_NEAR(refined[i][c], truth[i][c], 0.3) << "view " << i;
  }
  for (const auto& [image, count] : calls) EXPECT_LE(count, 2) << "image " << image;

  // View 1 fixed (its keypoints already in a database): it keeps its positions and anchors the tracks.
  input.fixed_images = {false, true, false};
  const auto anchored = AdjustKeypoints(
      input, [&](int i) { return maps[i]; }, FeaturemetricOptions{});
  EXPECT_EQ(anchored[1], input.network_xy[1]);
  EXPECT_NE(anchored[0], input.network_xy[0]);

  // In parts (the refine stage's shards): each part refines its images as the whole run does, and needs the maps of
  // its own images and of the references only.
  input.fixed_images.clear();
  for (const std::vector<bool>& part : {std::vector<bool>{true, false, false}, std::vector<bool>{false, true, true},
                                        std::vector<bool>{false, false, true}}) {
    input.refine_images = part;
    std::map<int, int> part_calls;
    const auto in_part = AdjustKeypoints(
        input,
        [&](int i) {
          ++part_calls[i];
          return maps[i];
        },
        FeaturemetricOptions{});
    for (int i = 0; i < 3; ++i) EXPECT_EQ(in_part[i], part[i] ? refined[i] : input.network_xy[i]) << "view " << i;
    for (const auto& [image, count] : part_calls) EXPECT_TRUE(image == 0 || part[image]) << "image " << image;
  }
  input.refine_images.clear();

  // The maps' features at the keypoints, sampled beforehand (at extraction): the same result, one map per image,
  // none for view 0, which holds references only.
  std::vector<KeypointFeatures> sampled;
  for (int i = 0; i < 3; ++i) sampled.push_back(SampleKeypointFeatures(maps[i], input.network_xy[i]));
  std::map<int, int> sampled_calls;
  const auto count_maps = [&](int i) {
    ++sampled_calls[i];
    return maps[i];
  };
  const auto sampled_of = [&](int i) { return sampled[i]; };
  EXPECT_EQ(AdjustKeypoints(input, count_maps, FeaturemetricOptions{}, nullptr, sampled_of), refined);
  EXPECT_EQ(sampled_calls, (std::map<int, int>{{1, 1}, {2, 1}}));
  // An image without them gives its references from its map.
  EXPECT_EQ(AdjustKeypoints(input, count_maps, FeaturemetricOptions{}, nullptr,
                            [&](int i) { return i == 0 ? KeypointFeatures{} : sampled[i]; }),
            refined);
  sampled[0].values.pop_back();  // view 0 holds the references
  EXPECT_THROW(AdjustKeypoints(input, count_maps, FeaturemetricOptions{}, nullptr, sampled_of), std::invalid_argument);

  input.refine_images = {true};
  EXPECT_THROW(AdjustKeypoints(
                   input, [&](int i) { return maps[i]; }, FeaturemetricOptions{}),
               std::invalid_argument);
}

TEST(AdjustKeypoints, LeavesUntrackedImagesAlone) {
  KeypointAdjustmentInput input;
  input.network_xy = {{1, 2}, {3, 4}};
  input.scores = {{0.5f}, {0.5f}};
  const auto refined = AdjustKeypoints(
      input, [](int) -> DenseFeatureMap { throw std::logic_error("no map needed"); }, FeaturemetricOptions{});
  EXPECT_EQ(refined, input.network_xy);
}

}  // namespace
}  // namespace superncn
