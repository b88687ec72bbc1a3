// Keypoint adjustment over a set of images: tracks from the pairwise matches, each track's reference observation
// fixed, every other observation refined towards the reference's feature (featuremetric.h). The images' feature maps
// come from a callback, one image at a time, so memory holds one map, never the collection's.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "refinement/featuremetric.h"
#include "refinement/tracks.h"

namespace superncn {

struct KeypointAdjustmentOptions {
  // Refine the keypoints of every track before verification.
  bool enabled = true;
  // Dense features refined on: the encoder's block 1, 2 or 3 (stride 1, 2, 4: the last conv before each pool) or
  // the 1/8 features of the merge (8).
  int feature_stride = 2;
  // The per-keypoint solve.
  FeaturemetricOptions featuremetric;
  // Store at extraction the map's windows around each keypoint (KeypointPatches), so that the refine stage reads
  // them instead of running the encoder again; false: smaller features files, the encoder runs again per image.
  bool store_patches = true;
  // Throws std::invalid_argument naming the field.
  void Check() const;
  // "name=value" lines of the options that change the refined keypoints, for the refined file's stamp.
  std::string Stamp() const;
};

struct KeypointAdjustmentInput {
  std::vector<std::vector<float>> network_xy;  // per image [N_i, 2], network pixels (centres at integers)
  std::vector<std::vector<float>> scores;      // per image [N_i]
  std::vector<PairKeypointMatches> pairs;      // indices into the images above
  std::vector<bool> fixed_images;              // per image (empty: none): never moved, they anchor the tracks
  // Per image (empty: all): whose observations this call refines. The others are neither moved nor preferred as
  // references, so that refining a collection in parts (the refine stage's shards) gives the whole run's result.
  std::vector<bool> refine_images;
};

// Whether a call on `input` refines image `image`'s observations: not fixed, and in refine_images.
bool RefinesImage(const KeypointAdjustmentInput& input, size_t image);

struct KeypointAdjustmentSummary {
  int num_tracks = 0;
  int num_refined = 0;    // observations that were optimised (not references)
  double mean_shift = 0;  // mean move of the refined observations, network pixels
};

// The refined network_xy per image (untracked keypoints, references, fixed images and those outside refine_images
// unchanged). map_of(i) returns image i's map; it is called at most twice per image (references first, then
// refinement) and only for an image holding an observation to refine or the reference of its track.
// keypoint_features_of(i) (when set) returns image i's map sampled at its network_xy (SampleKeypointFeatures, at
// the maps' stride) or an empty one: an image that has them gives its references without its map.
// moved_features (when set) gets per image the map sampled at the keypoints that moved (MovedKeypointFeatures;
// unrecorded for the images whose map was not needed for refinement). patches_of(i) (when set) returns image i's
// windows around every network_xy (CutKeypointPatches, at the maps' stride, covering options.max_shift) or empty
// ones: an image that has them is refined, and gives its references, without its map. Throws
// std::invalid_argument when the inputs' sizes or channel counts disagree.
std::vector<std::vector<float>> AdjustKeypoints(
    const KeypointAdjustmentInput& input, const std::function<DenseFeatureMap(int image)>& map_of,
    const FeaturemetricOptions& options, KeypointAdjustmentSummary* summary = nullptr,
    const std::function<KeypointFeatures(int image)>& keypoint_features_of = nullptr,
    std::vector<MovedKeypointFeatures>* moved_features = nullptr,
    const std::function<KeypointPatches(int image)>& patches_of = nullptr);

}  // namespace superncn
