// The paper's classical baselines with OpenCV: SIFT+KNN and AKAZE+KNN (Lowe ratio test) and ORB+GMS (the project's own
// GMS: Debian's OpenCV has no xfeatures2d). Also the "external tool" of the import tests and the example. Keypoints are
// converted to COLMAP's convention.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "colmap_db/types.h"

namespace superncn {

enum class ClassicalMethod { kSift, kAkaze, kOrbGms };
ClassicalMethod ClassicalMethodFromName(const std::string& name);  // "sift", "akaze", "orb_gms"
std::string ClassicalMethodName(ClassicalMethod method);

struct ClassicalOptions {
  // Detector / descriptor / matcher.
  ClassicalMethod method = ClassicalMethod::kSift;
  // Strongest keypoints kept (the paper: 1000; 10000 for ORB+GMS). 0 = default of the method.
  int max_keypoints = 0;
  // Lowe's ratio test threshold (SIFT, AKAZE).
  double ratio = 0.75;

  void Check() const;
  int EffectiveMaxKeypoints() const {
    return max_keypoints > 0 ? max_keypoints : (method == ClassicalMethod::kOrbGms ? 10000 : 1000);
  }
};

struct ClassicalFeatures {
  std::vector<cv::KeyPoint> keypoints;  // OpenCV convention (pixel centres at integers)
  cv::Mat descriptors;                  // one row per keypoint
  cv::Size image_size;
};

// Detects the strongest keypoints of a grayscale 8-bit image and describes them.
ClassicalFeatures DetectClassical(const cv::Mat& gray, const ClassicalOptions& options);
// Matches a to b: KNN + ratio test (SIFT, AKAZE) or brute force + GMS (ORB); made one-to-one.
FeatureMatches MatchClassical(const ClassicalFeatures& a, const ClassicalFeatures& b, const ClassicalOptions& options);
// Keypoints in COLMAP's convention (x + 0.5, y + 0.5), 4 columns (x, y, scale, orientation in radians).
Keypoints ToColmapKeypoints(const ClassicalFeatures& features);
// SIFT-like uint8 descriptors (float descriptors scaled and clamped to [0, 255]; binary ones unpacked to 0/255 bits
// would be too long, so they are kept as bytes).
Descriptors ToColmapDescriptors(const ClassicalFeatures& features);

}  // namespace superncn
