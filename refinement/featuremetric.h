// Featuremetric keypoint refinement: Pixel-Perfect SfM's keypoint adjustment (Lindenberger et al., ICCV 2021) with
// Ceres (its TinySolver: a keypoint is a problem of 2 parameters). A keypoint is moved, by at most a few pixels, to
// where the dense feature map of its image agrees best with a reference feature (the fixed observation of its track,
// tracks.h). Torch-free: maps are plain arrays. Thread-safety: free functions without shared state.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "util/parallel.h"

namespace superncn {

// Whether refinement takes maps of this many channels (32, 64 or 128: the encoder's conv1, conv2 and conv3 widths).
bool IsRefinementChannelCount(int channels);
// Whether refinement takes maps of this stride (1, 2, 4: the encoder's blocks; 8: the 1/8 features).
bool IsRefinementStride(int stride);

// A feature map over an image of the network's pixel grid (pixel centres at integers).
struct DenseFeatureMap {
  int channels = 0, height = 0, width = 0;
  // Network pixels per map pixel: map pixel (u, v) covers network pixels [stride u, stride (u + 1)).
  int stride = 1;
  std::vector<float> data;  // [height, width, channels], unit norm per pixel
  // Throws std::invalid_argument naming `where` when the sizes disagree or the channel count is not taken.
  void Check(const std::string& where) const;
};

struct FeaturemetricOptions {
  // Largest move of a keypoint along each axis, in network pixels (a box bound; Pixel-Perfect SfM: a few pixels).
  double max_shift = 2.0;
  // Scale of the Cauchy loss on the squared feature distance (unit features: distances in [0, 4]).
  double loss_scale = 0.25;
  // Solver (Levenberg-Marquardt) iterations per keypoint.
  int max_iterations = 20;
  // Threads solving keypoints in parallel (kAllCores: every core; each keypoint is its own problem, so the results
  // do not depend on it).
  int num_threads = kAllCores;
  // Throws std::invalid_argument naming the field.
  void Check() const;
};

// Bicubic sample of `map` at network position (x, y) (clamped at the borders): [channels].
std::vector<float> SampleFeature(const DenseFeatureMap& map, double x, double y);

// A map's features at an image's keypoints, as a track's reference samples them: what refinement needs of an image
// that holds references only. Sampled while the map exists (at extraction), they spare the map a second pass.
struct KeypointFeatures {
  int stride = 0;  // the map's (DenseFeatureMap::stride); 0: none sampled
  int channels = 0;
  std::vector<float> values;  // [N, channels]
  bool empty() const { return stride == 0; }
  // Throws std::invalid_argument naming `where` unless it is empty or holds num_keypoints x a refinement channel
  // count (IsRefinementChannelCount) at a refinement stride (IsRefinementStride).
  void Check(const std::string& where, size_t num_keypoints) const;
};

// SampleFeature of `map` at each keypoint xy[2k], xy[2k+1] (network pixels).
KeypointFeatures SampleKeypointFeatures(const DenseFeatureMap& map, const std::vector<float>& xy);

// The features of the keypoints a refinement moved, sampled at their refined positions while the image's map
// existed. Over the image's KeypointFeatures (sampled at extraction, before the move) they give its features at
// the refined keypoints, so that an image refined in one run gives later runs its references without its map.
struct MovedKeypointFeatures {
  int stride = 0;                   // the map's; 0: none recorded (the map is needed)
  int channels = 0;                 // 0 when nothing moved
  std::vector<uint32_t> keypoints;  // [M] the moved keypoints, ascending
  std::vector<float> values;        // [M, channels]
  bool recorded() const { return stride != 0; }
  // Throws std::invalid_argument naming `where` unless it is unrecorded or holds M ascending keypoints below
  // num_keypoints with M x a refinement channel count of values at a refinement stride.
  void Check(const std::string& where, size_t num_keypoints) const;
};

// `at_extraction` with the rows of `moved` replaced: the features at the refined keypoints. Empty when either is
// empty or they were sampled at different strides or channel counts (the map is needed then). Throws as Check.
KeypointFeatures ApplyMovedKeypointFeatures(KeypointFeatures at_extraction, const MovedKeypointFeatures& moved);

// Windows of an image's map around its keypoints, in half precision: every cell a keypoint's solve within
// max_shift can read (its box and the bicubic's support), so that the refine stage reads these, cut from the map at
// extraction, instead of running the encoder again. Sampling a window within its keypoint's box gives the map's own
// value (at half precision).
struct KeypointPatches {
  int stride = 0;  // the map's (DenseFeatureMap::stride); 0: none cut
  int channels = 0;
  double max_shift = 0;                     // the box they cover: a refinement with a larger max_shift needs the map
  int map_width = 0, map_height = 0;        // the map's size (the image: map size x stride network pixels)
  int window_width = 0, window_height = 0;  // cells of each window
  std::vector<int32_t> origins;             // [N, 2] (column, row): the map cell at each window's top-left corner
  std::vector<uint16_t> half_values;        // [N, window_height, window_width, channels], IEEE half-precision bits
  bool empty() const { return stride == 0; }
  size_t size() const { return origins.size() / 2; }
  // Whether refinement at this stride and max_shift can read these instead of the map.
  bool Cover(int refinement_stride, double refinement_max_shift) const;
  // Throws std::invalid_argument naming `where` unless it is empty or holds num_keypoints windows of a refinement
  // channel count (IsRefinementChannelCount) at a refinement stride (IsRefinementStride), inside the map.
  void Check(const std::string& where, size_t num_keypoints) const;
};

// Rounds `map` to the half precision that KeypointPatches store: sampling it then gives what its windows give, bit
// for bit, so that a refinement from the map and one from stored windows agree.
void RoundToHalfPrecision(DenseFeatureMap* map);

// The windows of `map` around each keypoint xy[2k], xy[2k+1] (network pixels) that a solve within max_shift reads.
KeypointPatches CutKeypointPatches(const DenseFeatureMap& map, const std::vector<float>& xy, double max_shift);

// The windows of `keypoints` (indices into patches) alone, in that order. Throws std::out_of_range past the end.
KeypointPatches SelectKeypointPatches(const KeypointPatches& patches, const std::vector<int>& keypoints);

// SampleFeature of the map at (x, y), from window `k` (exact within the keypoint's box): [channels].
std::vector<float> SamplePatchFeature(const KeypointPatches& patches, size_t k, double x, double y);

// SamplePatchFeature of each window k at xy[2k], xy[2k+1]: the map's KeypointFeatures at its half precision.
KeypointFeatures SampleKeypointFeatures(const KeypointPatches& patches, const std::vector<float>& xy);

// Each keypoint xy[2k], xy[2k+1] (network pixels, inside the map's image) moved within options.max_shift, and never
// out of the image (width x height x stride network pixels), to minimise the robust distance
// between `map` sampled there and references[k * channels ...] ([N, channels]). Returns the refined [N, 2]; a
// keypoint whose solve does not converge to a usable point keeps its position.
std::vector<float> AdjustTowardsReferences(const DenseFeatureMap& map, const std::vector<float>& xy,
                                           const std::vector<float>& references, const FeaturemetricOptions& options);
// The same from windows (patches[k] around xy[2k], xy[2k+1], cut for at least options.max_shift), the one solver:
// the map's overload cuts the map's windows (at half precision) and calls this. Throws std::invalid_argument when a
// window does not hold every cell its keypoint's solve reads.
std::vector<float> AdjustTowardsReferences(const KeypointPatches& patches, const std::vector<float>& xy,
                                           const std::vector<float>& references, const FeaturemetricOptions& options);

}  // namespace superncn
