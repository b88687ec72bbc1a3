// SIFT beside SuperNCN's keypoints (SuperNCNMatcherOptions::sift_max_features): OpenCV's SIFT on the image the
// network sees, RootSIFT descriptors kept as bytes as COLMAP keeps them, matched as COLMAP's matcher matches them
// (mutual nearest neighbours and Lowe's ratio). SIFT is invariant to the scale changes and in-plane rotations that
// the network and its 4D consensus are not (the magsac_pairs validation split loses them), and it is what COLMAP
// users trust where nothing changed between the photos.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace superncn {

inline constexpr int kSiftDimension = 128;

// One image's SIFT keypoints.
struct SiftKeypoints {
  std::vector<float> xy;             // [M, 2] in the grid of the image they were detected on (centres at integers)
  std::vector<float> response;       // [M] DoG response
  std::vector<uint8_t> descriptors;  // [M, 128] RootSIFT x 512, rounded and clamped to bytes (COLMAP's storage)
  int size() const { return static_cast<int>(response.size()); }
};

// RootSIFT (Arandjelovic & Zisserman 2012), rows in place: L1-normalised, square root, x 512 (COLMAP's scale); L2
// distances of the results compare Hellinger kernels. Rows must be CV_32F.
void ToRootSift(cv::Mat* descriptors);

// The strongest max_features SIFT keypoints (OpenCV's defaults otherwise) of an 8-bit gray image.
SiftKeypoints DetectSift(const cv::Mat& gray, int max_features);

// Mutual nearest neighbours of a's and b's descriptors ([Na, 128] and [Nb, 128] bytes) that pass Lowe's ratio test
// (best distance < max_ratio x second best, COLMAP's max_ratio); with each match its cosine similarity in `scores`.
std::vector<std::pair<uint32_t, uint32_t>> MatchSiftDescriptors(const std::vector<uint8_t>& a,
                                                                const std::vector<uint8_t>& b, float max_ratio,
                                                                std::vector<float>* scores);

// Inliers of a fundamental matrix that LO-RANSAC (OpenCV's USAC, seeded: the same count every run) fits to the
// matched points ([N] each, pixels), within max_error px of their epipolar lines; 0 below 8 matches.
int FundamentalInliers(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double max_error);

}  // namespace superncn
