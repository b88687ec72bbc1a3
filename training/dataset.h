// Training pairs for stage 1 and stage 2, from any image folders: "photo" folders (self-supervised: an image and its
// random warp, with synthetic domains) and "webcam" folders (each one static camera; two captures at different
// times, one warped; domains from the capture times in the file names). Nothing about particular folders is
// hard-coded: a RobotCar Seasons user points it at the traversals.
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "training/augment.h"

namespace superncn {

struct DatasetOptions {
  // Folders of unrelated photos (searched recursively).
  std::vector<std::string> photo_dirs;
  // Folders of static cameras: one camera per folder.
  std::vector<std::string> webcam_dirs;
  // Share of the photos held out for validation (a seeded draw), never trained on.
  double validation_fraction = 0.1;
  // Seed of the validation draw.
  unsigned split_seed = 42;
  // Long side the images are kept at in memory.
  int max_side = 480;
  // Training crop size.
  int crop_width = 320;
  int crop_height = 240;
  // Teacher keypoints per image (Shi-Tomasi with homographic adaptation).
  int max_teacher_keypoints = 400;
  // Random homographies of the teacher's homographic adaptation.
  int adaptation_warps = 8;
  // Probability that the warped image of a photo pair gets a synthetic night / fog / snow condition.
  double synthetic_domain_probability = 0.6;
  // Random warp of the pairs.
  HomographyOptions homography;

  bool Check() const;
};

struct TrainingImage {
  std::string name;
  cv::Mat bgr;                          // 8-bit, long side <= max_side
  std::vector<cv::Point2f> keypoints;   // teacher keypoints (pixel centres at integers)
  Domain domain = Domain::kDay;
  int camera = -1;                      // webcam folder index, -1 for photos
};

// One Siamese sample: B = warp(A-like image) with known homography H (A pixel -> B pixel, centres at integers).
struct PairSample {
  cv::Mat gray_a, gray_b;                        // CV_32F in [0, 1], crop_height x crop_width
  cv::Mat valid_b;                               // CV_32F, 1 where B has warped content
  cv::Matx33d H;
  std::vector<cv::Point2f> keypoints_a, keypoints_b;
  Domain domain_a = Domain::kDay, domain_b = Domain::kDay;
};

// The photo names held out for validation (seeded, sorted).
std::vector<std::string> ValidationSplit(const std::vector<std::string>& names, double fraction, unsigned seed);

// Shi-Tomasi response averaged over random homographies (homographic adaptation), non-maximum suppressed, strongest
// `max_keypoints`. gray: CV_8U.
std::vector<cv::Point2f> TeacherKeypoints(const cv::Mat& gray, int max_keypoints, int warps, std::mt19937* rng);

class TrainingSet {
 public:
  // Loads every training image (validation photos excluded) and computes the teacher keypoints once.
  explicit TrainingSet(const DatasetOptions& options);
  PairSample Sample(std::mt19937* rng) const;
  int num_photos() const { return num_photos_; }
  int num_webcam_images() const { return static_cast<int>(images_.size()) - num_photos_; }
  const std::vector<std::string>& validation_photos() const { return validation_; }

 private:
  PairSample PhotoPair(const TrainingImage& image, std::mt19937* rng) const;
  PairSample WebcamPair(const TrainingImage& a, const TrainingImage& b, std::mt19937* rng) const;
  DatasetOptions options_;
  std::vector<TrainingImage> images_;  // photos first, then webcam images
  std::vector<std::vector<int>> cameras_;  // webcam image indices per camera
  std::vector<std::string> validation_;
  int num_photos_ = 0;
};

}  // namespace superncn
