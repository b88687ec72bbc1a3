// The featuremetric keypoint refinement (refinement/keypoint_adjustment.h) on the matcher's features: tracks from the
// pairs' matches, each image's dense features from the matcher, the refined positions back in COLMAP's convention
// through the one conversion (matcher/coordinates.h).
#pragma once

#include <functional>
#include <vector>

#include "matcher/superncn_matcher.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

// Moves the tracked keypoints of `features` (keypoints and network_xy, in place), except those of the images
// marked in fixed_images (empty: none), which anchor their tracks, and of the images not marked in refine_images
// (empty: all; KeypointAdjustmentInput::refine_images). exif_orientation[i]: how image i was extracted
// (1: as stored). dense_of(i): image i's dense features at options.feature_stride
// (SuperNCNMatcher::ExtractDenseFeatures), asked for at most twice per image. keypoint_features_of(i) (when set):
// image i's RefinementSamplesOf().keypoint_features, or an empty one; those at options.feature_stride spare an image's
// map for its references (AdjustKeypoints). moved_features (when set): per image refined here (not fixed, in
// refine_images), its map at the keypoints that moved (recorded, possibly none), for a later run's references; the
// others unrecorded. patches_of(i) (when set): image i's RefinementSamplesOf().patches, or empty ones; those covering
// options (stride and max_shift) spare the image's map altogether. Throws std::invalid_argument when a map's grid does
// not fit its image's features.
KeypointAdjustmentSummary AdjustTrackedKeypoints(
    const KeypointAdjustmentOptions& options, const std::vector<PairKeypointMatches>& pairs,
    const std::vector<int>& exif_orientation, const std::function<DenseFeatures(int image)>& dense_of,
    std::vector<FeatureArrays>* features, const std::vector<bool>& fixed_images = {},
    const std::vector<bool>& refine_images = {},
    const std::function<KeypointFeatures(int image)>& keypoint_features_of = nullptr,
    std::vector<MovedKeypointFeatures>* moved_features = nullptr,
    const std::function<KeypointPatches(int image)>& patches_of = nullptr);

// What the refine stage reads of an image, sampled from its dense features at extraction (the same encoder pass).
struct RefinementSamples {
  KeypointFeatures keypoint_features;  // at the network's keypoints: the references of the tracks the image anchors
  KeypointPatches patches;             // the windows around them (options.store_patches, else empty): its solve's
};

// `dense` (from Extract(..., options.feature_stride, &dense) of the image of `features`) sampled at the network's
// keypoints as the refinement samples them (at half precision; from the windows when it cuts them). Throws
// std::invalid_argument when its grid does not fit the features' or its stride is not options.feature_stride.
RefinementSamples RefinementSamplesOf(DenseFeatures dense, const FeatureArrays& features,
                                      const KeypointAdjustmentOptions& options);

}  // namespace superncn
