// Training pairs for stage 1 and stage 2, from any image folders: "photo" folders (self-supervised: an image and its
// random warp, with synthetic domains) and "webcam" folders (each one static camera; two captures at different
// times, one warped; domains from the capture times in the file names). Nothing about particular folders is
// hard-coded: a RobotCar Seasons user points it at the traversals.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "examples/synthetic_conditions.h"
#include "matcher/feature_network.h"
#include "training/dataset_options.h"
#include "training/packed_set.h"
#include "util/epipolar.h"

namespace superncn {

struct TrainingImage {
  std::string name;
  cv::Mat bgr;                         // 8-bit, long side <= max_side
  std::vector<cv::Point2f> keypoints;  // teacher keypoints (pixel centres at integers)
  Domain domain = Domain::kDay;
  int camera = -1;  // webcam folder index, -1 for photos
};

// One Siamese sample: B = warp(A-like image) with known homography H (A pixel -> B pixel, centres at integers), or
// another view of A's scene with known epipolar geometry F (then H is the identity and unused).
struct PairSample {
  cv::Mat gray_a, gray_b;              // CV_32F in [0, 1], crop_height x crop_width
  cv::Mat valid_b;                     // CV_32F, 1 where B has warped content
  Homography H;                        // A pixel -> B pixel
  std::optional<FundamentalMatrix> F;  // multi-view pairs: x_b^T F x_a = 0 in crop pixels
  std::vector<cv::Point2f> keypoints_a, keypoints_b;
  Domain domain_a = Domain::kDay, domain_b = Domain::kDay;
};

// The photo names held out for validation (seeded, sorted).
std::vector<std::string> ValidationSplit(const std::vector<std::string>& names, double fraction, unsigned seed);

// Shi-Tomasi response averaged over random homographies (homographic adaptation), non-maximum suppressed, strongest
// `max_keypoints`. gray: CV_8U.
std::vector<cv::Point2f> TeacherKeypoints(const cv::Mat& gray, int max_keypoints, int warps, std::mt19937* rng);

// The maxima of a response map within 9 x 9 (4 px from the border, above 1 % of the map's maximum), strongest first,
// at most max_keypoints (pixel centres at integers). response: CV_32F. Both teachers' selection.
std::vector<cv::Point2f> StrongestLocalMaxima(const cv::Mat& response, int max_keypoints);

// Where the training keypoints come from: Shi-Tomasi with homographic adaptation (TeacherKeypoints), or, with
// DatasetOptions::teacher_model, a trained model's own keypoint map averaged over `adaptation_warps` seeded warps
// (SuperPoint's self-labelling round: the detector learns in one pass what its adapted map finds).
class KeypointTeacher {
 public:
  // Loads the teacher model, any SuperNCN checkpoint (its file named in any error).
  explicit KeypointTeacher(const DatasetOptions& options);
  // gray: CV_8U. The model teacher runs at the image's size rounded to multiples of 16, its keypoints scaled back.
  std::vector<cv::Point2f> Keypoints(const cv::Mat& gray, int max_keypoints, std::mt19937* rng) const;
  // Whether a model labels (false: Shi-Tomasi).
  bool is_model() const { return static_cast<bool>(model_features_); }

 private:
  int warps_ = 0;
  mutable FeatureNetwork model_features_{nullptr};  // null: Shi-Tomasi
};

// One training image before loading: photos (validation split excluded) first, then the webcam captures.
struct TrainingImageEntry {
  std::string path;
  Domain domain = Domain::kDay;  // photos: day; webcams: from the capture time
  int camera = -1;               // webcam folder index, -1 for photos
};
// The training images of options; the held-out photos' paths go to *validation (optional).
std::vector<TrainingImageEntry> ListTrainingImages(const DatasetOptions& options, std::vector<std::string>* validation);

// An image resized to cover width x height and centre-cropped to it (8-bit BGR). Throws naming the file.
cv::Mat LoadCentreCrop(const std::string& path, int width, int height);

// The training images of options (validation photos excluded, as TrainingSet) packed for the libtorch-only trainer:
// each resized to cover width x height and centre-cropped, in gray, with max_keypoints teacher keypoints computed on
// the packed image (homographic adaptation, options.adaptation_warps) and the webcam domains from capture times.
PackedTrainingSet PackTrainingSet(const DatasetOptions& options, int width, int height, int max_keypoints);

class TrainingSet {
 public:
  // Loads every training image (validation photos excluded) and computes the teacher keypoints once.
  explicit TrainingSet(const DatasetOptions& options);
  PairSample Sample(std::mt19937* rng) const;
  int num_photos() const { return num_photos_; }
  int num_webcam_images() const { return static_cast<int>(images_.size()) - num_photos_; }
  int num_multiview_images() const { return static_cast<int>(multiview_images_.size()); }
  int num_multiview_pairs() const { return static_cast<int>(multiview_pairs_.size()); }
  const std::vector<std::string>& validation_photos() const { return validation_; }

 private:
  PairSample PhotoPair(const TrainingImage& image, std::mt19937* rng) const;
  PairSample WebcamPair(const TrainingImage& a, const TrainingImage& b, std::mt19937* rng) const;
  PairSample MultiviewPair(int a, int b, std::mt19937* rng) const;
  struct MultiviewImage {
    TrainingImage image;
    StrechaCameraPose camera;  // K scaled to the loaded image
  };
  DatasetOptions options_;
  std::vector<TrainingImage> images_;      // photos first, then webcam images
  std::vector<std::vector<int>> cameras_;  // webcam image indices per camera
  std::vector<std::string> validation_;
  int num_photos_ = 0;
  std::vector<MultiviewImage> multiview_images_;
  std::vector<std::pair<int, int>> multiview_pairs_;  // neighbouring views of one scene
};

}  // namespace superncn
