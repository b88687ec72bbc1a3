// The wide-baseline protocol of train/multiview/magsac_pairs (its README): a method's raw matches of a pair give a
// fundamental matrix (OpenCV's USAC_MAGSAC, 1.5 px, 0.9999, 20000 iterations); the pair's score at t px is the share
// of its ground-truth correspondences within t px (symmetric epipolar distance) of that F. A pair with fewer than 8
// matches or a failed estimate scores 0, never dropped. Mean over pairs at 5 / 10 / 20 px.
//
// Conventions: the ground truth (`<name>_corr.txt`: xA yA xB yB) is in OpenCV's pixel-centre convention of the
// stored images; methods return COLMAP's ((0,0) = top-left corner), converted in RunCorrespondencePairs.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bench/eval_method.h"

namespace superncn {

struct CorrespondencePair {
  std::string subset;  // "fundamental" or "homography"
  std::string name;    // e.g. "boat"
  std::string path_a, path_b;
  std::vector<cv::Point2d> gt_a, gt_b;  // pixel-centre convention, stored images
};

// Every `<name>_corr.txt` with its `<name>A.jpg` and `<name>B.jpg` in dir/fundamental and dir/homography, sorted by
// subset and name. Throws std::runtime_error naming the file for a missing image, a malformed line or no pairs.
std::vector<CorrespondencePair> LoadCorrespondencePairs(const std::string& dir);

// The thresholds of the protocol, pixels.
inline const std::vector<double> kCorrespondenceThresholds = {5, 10, 20};
// Fewer matches than this cannot give a fundamental matrix: the pair scores 0.
inline constexpr int kMinFundamentalMatches = 8;

struct CorrespondenceScore {
  std::vector<double> recall;  // at kCorrespondenceThresholds
  int num_matches = 0;
  int num_inliers = 0;  // MAGSAC's inliers of the estimated F
};

// Mean of each point's distance to the epipolar line of the other (x_b^T F x_a = 0), pixels.
std::vector<double> SymmetricEpipolarDistances(const cv::Matx33d& F, const std::vector<cv::Point2d>& points_a,
                                               const std::vector<cv::Point2d>& points_b);

// The protocol's score of one pair's matches (pixel-centre convention, stored images).
CorrespondenceScore ScoreCorrespondences(const CorrespondencePair& pair, const std::vector<cv::Point2d>& matches_a,
                                         const std::vector<cv::Point2d>& matches_b);

// Every pair through method (images at most max_image_size on the long side; magsac_pairs' are <= 1024 px, so the
// command's default sees them whole), scored at the stored size.
std::vector<CorrespondenceScore> RunCorrespondencePairs(const std::vector<CorrespondencePair>& pairs,
                                                        const std::string& set_id, int max_image_size,
                                                        EvalMethod* method);

struct CorrespondenceSummary {
  int num_pairs = 0;
  std::vector<double> mean_recall;  // at kCorrespondenceThresholds
  double mean_matches = 0;
  int pairs_below_half = 0;  // pairs whose recall at 10 px is below 0.5: the ones a method loses
};
CorrespondenceSummary SummariseCorrespondences(const std::vector<CorrespondenceScore>& scores);

}  // namespace superncn
