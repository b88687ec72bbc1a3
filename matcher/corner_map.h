// Classical keypoint maps for the cell keypoints (cell_keypoints.h), in place of or beside the network's keypoint
// map: the Shi-Tomasi response that labels the network's keypoints in training (training/dataset.h), optionally
// averaged over seeded warps (keypoint_adaptation.h) at milliseconds a warp instead of an encoder pass. Torch-free.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "util/choices.h"

namespace superncn {

// Where the keypoint map that picks each image's keypoints comes from.
enum class KeypointDetector {
  kNetwork,               // the network's keypoint decoder (SuperPoint's 65-way softmax)
  kShiTomasi,             // the training teacher: Shi-Tomasi's corner response
  kNetworkTimesShiTomasi  // their product: a corner the network also scores
};
// Its names: "network", "shi_tomasi", "network_x_shi_tomasi". Parse throws std::invalid_argument listing them.
const ChoiceTable<KeypointDetector>& KeypointDetectorChoices();
KeypointDetector ParseKeypointDetector(const std::string& name);
std::string KeypointDetectorName(KeypointDetector detector);

// Shi-Tomasi's response (the smaller eigenvalue of the 3 x 3 structure tensor, 3 x 3 Sobel) of image (CV_32F in
// [0, 1]), CV_32F of its size: the teacher's map.
cv::Mat ShiTomasiResponse(const cv::Mat& image);

// ShiTomasiResponse averaged with its value on `warps` seeded warps of the image (AdaptationHomographies with
// `seed`, mirrored border as the teacher's), then divided by its maximum, so it lies in [0, 1] (all zeros for a
// flat image). image: CV_32F in [0, 1].
cv::Mat ShiTomasiKeypointMap(const cv::Mat& image, int warps, unsigned seed);

}  // namespace superncn
