// Stage 3 of SuperNCN: from coarse NC cell matches to pixel-accurate keypoint matches.
//
// Each image gets a fixed keypoint set (the same for every pair it is in, so COLMAP tracks can form): per 16x16
// cell, the argmax of the keypoint map in each of its four 8x8 quadrants (optionally thresholded, optionally only a
// local maximum of the map). For each NC cell match, the keypoints of the two cells (and, optionally, of the matched
// cell's neighbours in B) are matched by mutual nearest neighbour in descriptor space; each keypoint is used at most
// once per pair. Torch-free: plain arrays.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "matcher/neighbourhood_consensus.h"

namespace superncn {

// An image's keypoints on the network's pixel grid, grouped by 16x16 cell.
struct CellKeypoints {
  int cells_h = 0, cells_w = 0;            // grid of 16x16 cells
  std::vector<float> xy;                   // [N, 2] network pixel coordinates (centres at integers)
  std::vector<float> score;                // [N] keypoint probability
  std::vector<int> cell;                   // [N] cell index row * cells_w + col
  std::vector<std::vector<int>> by_cell;   // cell index -> keypoint indices
  std::vector<float> descriptors;          // [N, dim], unit norm
  int dim = 0;
  int size() const { return static_cast<int>(score.size()); }
};

// Sub-pixel position of a keypoint around its argmax pixel: none (the pixel), parabola (per axis, the peak of the
// parabola through the log-probabilities at -1, 0, +1: within half a pixel), centroid (probability-weighted mean of
// the 3x3 window).
enum class KeypointRefinement { kNone, kParabola, kCentroid };
// "none" | "parabola" | "centroid"; throws std::invalid_argument otherwise.
KeypointRefinement ParseKeypointRefinement(const std::string& name);

// Picks up to 4 keypoints per 16x16 cell, one per 8x8 quadrant: prob is [H, W] row-major (H, W multiples of 16).
// Keypoints with probability < threshold are dropped. nms_radius 0: the quadrant's argmax (the paper). nms_radius r > 0:
// the quadrant's strongest pixel that is a maximum of the whole map's (2r+1) x (2r+1) window around it, or none; a
// quadrant's argmax that sits on the flank of a peak across the quadrant border is a product of the fixed grid, which
// does not move with the scene, so it is not repeatable.
inline constexpr int kMaxKeypointNmsRadius = 8;
CellKeypoints SelectCellKeypoints(const std::vector<float>& prob, int H, int W, float threshold,
                                  KeypointRefinement refinement = KeypointRefinement::kNone, int nms_radius = 0);
// One keypoint per cell at its centre (the "plain cell-centre" variant).
CellKeypoints CellCentreKeypoints(int cells_h, int cells_w);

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
