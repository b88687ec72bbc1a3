// Keypoint-level spatial consistency after the merge: a match survives when its neighbours agree with it.
//
// NC makes the coarse cell matches consistent, but inside a matched cell the merge can still pair the wrong keypoint
// (the true one was not detected in B, or a look-alike is closer in descriptor space): those matches are off by
// 3-16 px and no cell-level filter sees them. Scenes move locally like an affine map, so each match is predicted from
// the matches around it in A: a small seeded RANSAC fits an affine map to its K nearest neighbouring matches (the
// match itself excluded), and the match is kept when that fit has enough inliers and predicts its B keypoint within
// max_residual px. Torch-free; positions on any common pixel grid.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace superncn {

struct LocalConsistencyOptions {
  // Defaults chosen on the dev sets (v4, 480 px, models/MODEL_CARD.md): 4 px keeps 62-81 % of the correct matches
  // and doubles or triples precision; 3 px is stricter (47-62 % kept), 5 px looser.
  // Largest distance (px) between the fitted prediction and a match's B keypoint; 0 turns the filter off.
  float max_residual = 4.0f;
  // Neighbouring matches (nearest in A) the local affine map is fitted to.
  int num_neighbours = 32;
  // Neighbours farther than this (px, in A) are not used.
  float radius = 96.0f;
  // Neighbours that must agree with the fitted map (within max_residual) for it to predict anything.
  int min_support = 5;
  // RANSAC hypotheses (affine maps from 3 neighbours) per match.
  int num_hypotheses = 64;
  // Seed of the hypotheses' draws (each match draws from seed + its index: the result does not depend on order).
  uint32_t seed = 7;
  // Threads for the per-match fits; the result does not depend on it.
  int num_threads = 1;
  bool enabled() const { return max_residual > 0; }
  // Throws std::invalid_argument naming the field.
  void Check() const;
};

// xy_a, xy_b: [N, 2] positions of the N matches' keypoints in A and B. Returns, per match, whether it is consistent
// with its neighbourhood (all true when the filter is off).
std::vector<bool> LocallyConsistentMatches(const std::vector<float>& xy_a, const std::vector<float>& xy_b,
                                           const LocalConsistencyOptions& options);

struct GuidedMatch {
  int idx_a = 0, idx_b = 0;
  float similarity = 0;  // cosine similarity of the two descriptors
};

// Guided matching: every keypoint of A left unmatched is predicted into B by the local affine map of the given
// (consistent) matches around it, and paired with the most similar unmatched B keypoint within max_residual px of
// the prediction whose cosine similarity is >= min_similarity; one-to-one, the most similar first. Recovers matches
// whose merge candidate lost to a look-alike. xy_a [Na, 2], xy_b [Nb, 2]; descriptors [Na, dim], [Nb, dim] unit;
// matches: (index in A, index in B). Returns only the new matches.
std::vector<GuidedMatch> GuidedMatches(const std::vector<float>& xy_a, const std::vector<float>& xy_b,
                                       const std::vector<std::pair<int, int>>& matches, const float* descriptors_a,
                                       const float* descriptors_b, int dim, const LocalConsistencyOptions& options,
                                       float min_similarity);

}  // namespace superncn
