#include "refinement/keypoint_adjustment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <random>

#include "refinement/smooth_field_test_util.h"

namespace superncn {
namespace {

// Three views of one smooth field, translated by t_i; keypoint k sits at p_k - t_i in view i (`truth`), views 1
// and 2 up to 2 px off. View 0 scores highest. All three pairs match every keypoint.
struct ThreeViews {
  std::vector<DenseFeatureMap> maps;
  KeypointAdjustmentInput input;
  std::vector<std::vector<float>> truth;
  static constexpr int kKeypoints = 25;
};

ThreeViews MakeThreeViews() {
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
  const int n = ThreeViews::kKeypoints;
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
  return {std::move(maps), std::move(input), std::move(truth)};
}

TEST(AdjustKeypoints, MovesEveryObservationOntoItsReference) {
  // View 0 holds the references and stays; the others land within 0.3 px.
  ThreeViews v = MakeThreeViews();
  auto& maps = v.maps;
  auto& truth = v.truth;
  auto& input = v.input;
  const int n = ThreeViews::kKeypoints;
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
  // Each image's windows around its keypoints (stored at extraction): the same result without any map, from maps
  // at half precision, as the pipeline gives them.
  std::vector<DenseFeatureMap> half_maps = maps;
  for (DenseFeatureMap& m : half_maps) RoundToHalfPrecision(&m);
  const auto half_map_of = [&](int i) { return half_maps[i]; };
  std::vector<KeypointPatches> windows;
  for (int i = 0; i < 3; ++i) windows.push_back(CutKeypointPatches(half_maps[i], input.network_xy[i], 2.0));
  const auto from_maps = AdjustKeypoints(input, half_map_of, FeaturemetricOptions{});
  const auto no_map = [](int) -> DenseFeatureMap { throw std::logic_error("no map needed"); };
  std::vector<MovedKeypointFeatures> moved_from_windows, moved_from_maps;
  EXPECT_EQ(AdjustKeypoints(input, no_map, FeaturemetricOptions{}, nullptr, nullptr, &moved_from_windows,
                            [&](int i) { return windows[i]; }),
            from_maps);
  AdjustKeypoints(input, half_map_of, FeaturemetricOptions{}, nullptr, nullptr, &moved_from_maps);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(moved_from_windows[i].keypoints, moved_from_maps[i].keypoints) << "view " << i;
    EXPECT_EQ(moved_from_windows[i].values, moved_from_maps[i].values) << "view " << i;
  }
  // Tracks in another order than the keypoints': the moved keypoints are still recorded in ascending order.
  KeypointAdjustmentInput reversed = input;
  reversed.pairs = {{0, 1, {}}};  // view 0's keypoint k with view 1's n - 1 - k
  for (int k = 0; k < n; ++k) reversed.pairs[0].matches.emplace_back(k, n - 1 - k);
  std::vector<MovedKeypointFeatures> moved_reversed;
  AdjustKeypoints(reversed, no_map, FeaturemetricOptions{}, nullptr, nullptr, &moved_reversed,
                  [&](int i) { return windows[i]; });
  ASSERT_GT(moved_reversed[1].keypoints.size(), 1u);
  EXPECT_NO_THROW(moved_reversed[1].Check("view 1", ThreeViews::kKeypoints));
  // Windows for a smaller box than the solve's are not used: the maps are.
  std::map<int, int> half_calls;
  EXPECT_EQ(AdjustKeypoints(
                input,
                [&](int i) {
                  ++half_calls[i];
                  return half_maps[i];
                },
                FeaturemetricOptions{}, nullptr, nullptr, nullptr,
                [&](int i) { return CutKeypointPatches(half_maps[i], input.network_xy[i], 1.0); }),
            from_maps);
  EXPECT_EQ(half_calls.size(), 3u);

  sampled[0].values.pop_back();  // view 0 holds the references
  EXPECT_THROW(AdjustKeypoints(input, count_maps, FeaturemetricOptions{}, nullptr, sampled_of), std::invalid_argument);

  input.refine_images = {true};
  EXPECT_THROW(AdjustKeypoints(
                   input, [&](int i) { return maps[i]; }, FeaturemetricOptions{}),
               std::invalid_argument);
}

// A run refines view 1 against view 0; a later run adds view 2, matched with view 1 only, view 1 fixed at its
// refined keypoints and holding the references. The features the first run sampled at the moved keypoints, over
// those sampled at extraction, give the second run the references of the map: the same result, view 2's map only.
TEST(AdjustKeypoints, MovedKeypointsFeaturesGiveALaterRunTheReferencesWithoutTheMap) {
  ThreeViews v = MakeThreeViews();
  const auto& maps = v.maps;
  const auto& truth = v.truth;
  const auto& views = v.input;
  KeypointAdjustmentInput first;
  first.network_xy = {views.network_xy[0], views.network_xy[1]};
  first.scores = {views.scores[0], views.scores[1]};
  first.pairs = {views.pairs[0]};  // (0, 1)
  std::vector<MovedKeypointFeatures> moved;
  const auto refined = AdjustKeypoints(
      first, [&](int i) { return maps[i]; }, FeaturemetricOptions{}, nullptr, nullptr, &moved);
  ASSERT_EQ(moved.size(), 2u);
  EXPECT_FALSE(moved[0].recorded()) << "view 0 holds references only";
  ASSERT_TRUE(moved[1].recorded());
  EXPECT_EQ(moved[1].stride, 4);
  size_t num_moved = 0;
  for (size_t k = 0; k < refined[1].size() / 2; ++k) {
    num_moved +=
        refined[1][2 * k] != first.network_xy[1][2 * k] || refined[1][2 * k + 1] != first.network_xy[1][2 * k + 1];
  }
  EXPECT_GT(num_moved, 0u);
  EXPECT_EQ(moved[1].keypoints.size(), num_moved);
  EXPECT_NO_THROW(moved[1].Check("view 1", ThreeViews::kKeypoints));

  KeypointAdjustmentInput second;
  second.network_xy = {refined[1], views.network_xy[2]};
  second.scores = {views.scores[1], views.scores[2]};
  second.pairs = {views.pairs[1]};  // (1, 2), as (0, 1) of this call
  second.pairs[0].image_a = 0;
  second.pairs[0].image_b = 1;
  second.fixed_images = {true, false};
  const std::vector<DenseFeatureMap> second_maps = {maps[1], maps[2]};
  std::map<int, int> calls;
  const auto count_maps = [&](int i) {
    ++calls[i];
    return second_maps[i];
  };
  const auto with_map = AdjustKeypoints(second, count_maps, FeaturemetricOptions{});
  EXPECT_EQ(calls, (std::map<int, int>{{0, 1}, {1, 1}}));
  const KeypointFeatures at_extraction = SampleKeypointFeatures(maps[1], views.network_xy[1]);
  const KeypointFeatures at_refined = ApplyMovedKeypointFeatures(at_extraction, moved[1]);
  EXPECT_EQ(at_refined.values, SampleKeypointFeatures(maps[1], refined[1]).values);
  calls.clear();
  const auto without_map = AdjustKeypoints(second, count_maps, FeaturemetricOptions{}, nullptr,
                                           [&](int i) { return i == 0 ? at_refined : KeypointFeatures{}; });
  EXPECT_EQ(without_map, with_map);
  EXPECT_EQ(calls, (std::map<int, int>{{1, 1}}));
  for (size_t c = 0; c < truth[2].size(); ++c) EXPECT_NEAR(without_map[1][c], truth[2][c], 0.3);

  // Unrecorded or of another stride: the map is needed. Out of order or out of range: refused.
  EXPECT_TRUE(ApplyMovedKeypointFeatures(at_extraction, MovedKeypointFeatures{}).empty());
  MovedKeypointFeatures other = moved[1];
  other.stride = 2;
  EXPECT_TRUE(ApplyMovedKeypointFeatures(at_extraction, other).empty());
  MovedKeypointFeatures bad = moved[1];
  bad.keypoints.back() = ThreeViews::kKeypoints;
  EXPECT_THROW(ApplyMovedKeypointFeatures(at_extraction, bad), std::invalid_argument);
  if (bad.keypoints.size() > 1) {
    bad = moved[1];
    std::swap(bad.keypoints[0], bad.keypoints[1]);
    EXPECT_THROW(ApplyMovedKeypointFeatures(at_extraction, bad), std::invalid_argument);
  }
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
