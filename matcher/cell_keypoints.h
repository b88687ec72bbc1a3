// The per-image half of stage 3: each image gets one fixed keypoint set (the same for every pair it is in, so COLMAP
// tracks can form): per 16x16 cell, the argmax of the keypoint map in each of its four 8x8 quadrants (optionally
// thresholded, optionally only a local maximum of the map). Torch-free: plain arrays.
#pragma once

#include <string>
#include <vector>

#include "util/choices.h"

namespace superncn {

// An image's keypoints on the network's pixel grid, grouped by 16x16 cell.
struct CellKeypoints {
  int cells_h = 0, cells_w = 0;           // grid of 16x16 cells
  std::vector<float> xy;                  // [N, 2] network pixel coordinates (centres at integers)
  std::vector<float> score;               // [N] keypoint probability
  std::vector<int> cell;                  // [N] cell index row * cells_w + col
  std::vector<std::vector<int>> by_cell;  // cell index -> keypoint indices
  std::vector<float> descriptors;         // [N, dim], unit norm
  int dim = 0;
  int size() const { return static_cast<int>(score.size()); }
};

// Sub-pixel position of a keypoint around its argmax pixel: none (the pixel), parabola (per axis, the peak of the
// parabola through the log-probabilities at -1, 0, +1: within half a pixel), centroid (probability-weighted mean of
// the 3x3 window).
enum class SubpixelMethod { kNone, kParabola, kCentroid };
// Its names: "none", "parabola", "centroid". Parse throws std::invalid_argument listing them.
const ChoiceTable<SubpixelMethod>& SubpixelMethodChoices();
SubpixelMethod ParseSubpixelMethod(const std::string& name);
std::string SubpixelMethodName(SubpixelMethod subpixel);

// Picks up to 4 keypoints per 16x16 cell, one per 8x8 quadrant: prob is [H, W] row-major (H, W multiples of 16).
// Keypoints with probability < threshold are dropped, and none is placed on a pixel whose prob is < 0 (masked).
// nms_radius 0: the quadrant's argmax (the paper). nms_radius r > 0: the quadrant's strongest pixel that is a maximum
// of the whole map's (2r+1) x (2r+1) window around it, or none; a quadrant's argmax that sits on the flank of a peak
// across the quadrant border is a product of the fixed grid, which does not move with the scene, so it is not
// repeatable.
inline constexpr int kMaxKeypointNmsRadius = 8;
CellKeypoints SelectCellKeypoints(const std::vector<float>& prob, int H, int W, float threshold,
                                  SubpixelMethod subpixel = SubpixelMethod::kNone, int nms_radius = 0);
// One keypoint per cell at its centre (the "plain cell-centre" variant).
CellKeypoints CellCentreKeypoints(int cells_h, int cells_w);

}  // namespace superncn
