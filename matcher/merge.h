// Stage 3 of SuperNCN: from coarse NC cell matches to pixel-accurate keypoint matches.
//
// For each NC cell match, the keypoints of the two cells (matcher/cell_keypoints.h; optionally also those of the
// matched cell's neighbours in B) are matched by mutual nearest neighbour in descriptor space; each keypoint is used
// at most once per pair. Torch-free: plain arrays.
#pragma once

#include <cstdint>
#include <vector>

#include "matcher/cell_keypoints.h"
#include "matcher/cell_match.h"

namespace superncn {

struct MergeOptions {
  // Cells around the matched cell of B whose keypoints are candidates (0: the matched cell only, 1: 3x3).
  int neighbour_radius = 0;
  // Minimum cosine similarity of a keypoint match.
  float min_similarity = 0.0f;
  // Lowe's ratio inside the merge: an A keypoint's best candidate in B must be closer (descriptor distance) than
  // max_ratio x the second best; 1 keeps every mutual match. Rejects the A keypoints whose true match is not among
  // the candidates (not detected in B, or outside the searched cells), which mutual matching alone cannot.
  float max_ratio = 1.0f;
  void Check() const;
};

struct KeypointMatch {
  uint32_t idx_a = 0, idx_b = 0;
  float score = 0;  // NC cell score x descriptor similarity
};

// Matches keypoints inside the matched cells; one-to-one over the pair (greedy by score).
std::vector<KeypointMatch> MergeCellMatches(const std::vector<CellMatch>& cell_matches, const CellKeypoints& a,
                                            const CellKeypoints& b, const MergeOptions& options);

}  // namespace superncn
