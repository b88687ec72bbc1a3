#include "refinement/tracks.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

TEST(BuildTracks, JoinsChainsAndPicksTheMostMatchedReference) {
  // Image 0 keypoint 1 - image 1 keypoint 0 - image 2 keypoint 2, and 0:1 - 2:2 directly: one track of 3 where
  // every observation has 2 matches, so the highest score (image 2's) is the reference. 0:0 - 1:1 is a second track.
  const std::vector<int> n = {2, 2, 3};
  const std::vector<std::vector<float>> scores = {{0.5f, 0.1f}, {0.2f, 0.3f}, {0.0f, 0.0f, 0.9f}};
  const std::vector<PairKeypointMatches> pairs = {{0, 1, {{1, 0}, {0, 1}}}, {1, 2, {{0, 2}}}, {0, 2, {{1, 2}}}};
  const std::vector<Track> tracks = BuildTracks(n, scores, pairs);
  ASSERT_EQ(tracks.size(), 2u);
  EXPECT_EQ(tracks[0].observations, (std::vector<Observation>{{0, 0}, {1, 1}}));
  EXPECT_EQ(tracks[0].reference, 0);  // equal degree, image 0's keypoint scores 0.5 > 0.3
  EXPECT_EQ(tracks[1].observations, (std::vector<Observation>{{0, 1}, {1, 0}, {2, 2}}));
  EXPECT_EQ(tracks[1].reference, 2);
}

TEST(BuildTracks, DegreeBeatsScore) {
  // 1:0 is matched to both 0:0 and 2:0; its low score does not matter.
  const std::vector<PairKeypointMatches> pairs = {{0, 1, {{0, 0}}}, {1, 2, {{0, 0}}}};
  const std::vector<Track> tracks = BuildTracks({1, 1, 1}, {{0.9f}, {0.1f}, {0.8f}}, pairs);
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].observations[tracks[0].reference], (Observation{1, 0}));
}

TEST(BuildTracks, AFixedImageHoldsTheReference) {
  // As DegreeBeatsScore, but image 2's keypoints must not move: it anchors the track.
  const std::vector<PairKeypointMatches> pairs = {{0, 1, {{0, 0}}}, {1, 2, {{0, 0}}}};
  const std::vector<Track> tracks = BuildTracks({1, 1, 1}, {{0.9f}, {0.1f}, {0.8f}}, pairs, {false, false, true});
  ASSERT_EQ(tracks.size(), 1u);
  EXPECT_EQ(tracks[0].observations[tracks[0].reference], (Observation{2, 0}));
  EXPECT_THROW(BuildTracks({1, 1, 1}, {{0.f}, {0.f}, {0.f}}, pairs, {true}), std::invalid_argument);
}

TEST(BuildTracks, RefusesIndicesOutOfRange) {
  EXPECT_THROW(BuildTracks({1, 1}, {{0.f}, {0.f}}, {{0, 1, {{0, 1}}}}), std::invalid_argument);
  EXPECT_THROW(BuildTracks({1, 1}, {{0.f}, {0.f}}, {{0, 2, {{0, 0}}}}), std::invalid_argument);
  EXPECT_THROW(BuildTracks({2}, {{0.f}}, {}), std::invalid_argument);
}

TEST(BuildTracks, UnmatchedKeypointsMakeNoTracks) {
  EXPECT_TRUE(BuildTracks({3, 4}, {{0, 0, 0}, {0, 0, 0, 0}}, {{0, 1, {}}}).empty());
}

}  // namespace
}  // namespace superncn
