// The keypoint probability map of one image under the feature network, with or without homographic adaptation: the
// one place that turns the network's logits into a map, shared by the matcher's keypoints and the self-training
// teacher's labels (training/dataset.h), so the labels are what inference would pick from.
#pragma once

#include <torch/torch.h>

#include <opencv2/core.hpp>

#include "matcher/corner_map.h"
#include "matcher/feature_network.h"

namespace superncn {

// image: CV_32F in [0, 1], H x W multiples of 16 (the encoder's). warps > 0 averages the map with that many seeded
// homographies of the image (keypoint_adaptation.h, seed `seed`), each rendered at warp_scale of the image's sides
// (in (0, 1], rounded to multiples of 16: WarpSizeOf). logits: the image's own keypoint logits [1, 65, H/8, W/8]
// when the caller has them from a full pass (undefined: computed here). Runs on the network's device, without
// gradients. Returns [H, W] CV_32F.
cv::Mat KeypointProbabilityMap(FeatureNetwork& features, const cv::Mat& image, int warps, unsigned seed,
                               const torch::Tensor& logits = {}, double warp_scale = 1.0);

// The size an adaptation warp of a width x height image is rendered at: warp_scale of each side, rounded to a
// multiple of 16 (the encoder's), at least 16. Throws std::invalid_argument for a scale outside (0, 1].
cv::Size WarpSizeOf(int width, int height, double warp_scale);

// The keypoint map of `detector` ([H, W] CV_32F): the network's (KeypointProbabilityMap, seed 0), Shi-Tomasi's
// (ShiTomasiKeypointMap, seed 0, no encoder pass beyond `logits`) or their product, each with `warps` adaptation
// warps (the network's at warp_scale). image and logits as KeypointProbabilityMap's.
cv::Mat DetectorKeypointMap(FeatureNetwork& features, const cv::Mat& image, KeypointDetector detector, int warps,
                            const torch::Tensor& logits = {}, double warp_scale = 1.0);

// Marks *prob [H, W] CV_32F -1 (no keypoint: cell_keypoints.h) wherever the image (CV_32F in [0, 1], the same size)
// is flat: the standard deviation of its 9 x 9 window below min_contrast gray levels (of 255). The network answers
// an edge-free image with faint keypoints everywhere, and its zero padding with strong ones along the border; there
// is nothing to match in either. min_contrast 0: nothing is marked.
void SuppressFlatRegions(const cv::Mat& image, float min_contrast, cv::Mat* prob);

}  // namespace superncn
