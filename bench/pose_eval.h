// The relative-pose protocol (paper section 5): for a pair with known intrinsics and relative pose, the matches give an
// essential matrix (5-point solver in RANSAC, cv::findEssentialMat) and a pose (cv::recoverPose); errors
//   R_err = arccos((tr(R^T R_hat) - 1) / 2) in degrees,  t_err = || (|T| / |T_hat|) T_hat - T || / |T|,
// success ratios at R_err < 1, 2, 5, 10 deg and t_err < 0.1, 0.25, 0.5 |T|. A pair with fewer than 5 matches or a
// failed RANSAC is a failure (infinite errors), never dropped.
//
// Conventions: intrinsics K are in OpenCV's pixel-centre convention at the image's original resolution; the relative
// pose maps camera 0 to camera 1 (x_1 = R x_0 + t). Loaders convert each dataset's convention in one place.
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bench/eval_method.h"

namespace superncn {

struct PoseView {
  std::string path;      // image file
  cv::Matx33d K;         // pixel-centre convention, original resolution
  double radial_k1 = 0;  // SIMPLE_RADIAL distortion (aachen); 0 for pinhole data
};

struct PosePair {
  std::string set;  // e.g. "strecha/fountain-P11"
  PoseView view0, view1;
  cv::Matx33d R;  // camera 0 -> camera 1
  cv::Vec3d t;    // x_1 = R x_0 + t; |t| is the distance between the camera centres
};

// strecha scene folder (images/, <cameras_folder>/NNNN.jpg.camera; R camera-to-world, C centre): all pairs.
// eval/strecha names the cameras folder gt_dense_cameras, train/multiview's copies name it cameras.
std::vector<PosePair> LoadStrechaPairs(const std::string& scene_dir, const std::string& set_name,
                                       const std::string& cameras_folder = "gt_dense_cameras",
                                       const std::string& images_folder = "images");
// Ground-truth camera centres of a strecha scene by image name (for the reconstruction protocol).
std::map<std::string, cv::Vec3d> LoadStrechaCentres(const std::string& scene_dir,
                                                    const std::string& cameras_folder = "gt_dense_cameras");
// middlebury_mview folder with <x>_par.txt (P = K [R | t]): neighbouring views around the ring (i, i+1 mod n).
std::vector<PosePair> LoadMiddleburyPairs(const std::string& dir, const std::string& set_name);
// SuperGlue pair file (name0 name1 rot0 rot1 K0(9) K1(9) T_0to1(16)); images relative to image_dir.
std::vector<PosePair> LoadSuperGluePairs(const std::string& pairs_file, const std::string& image_dir,
                                         const std::string& set_name);
// aachen_night_sample/poses_intrinsics.txt (COLMAP SIMPLE_RADIAL, world->camera quaternion): all pairs of its images.
std::vector<PosePair> LoadColmapPosePairs(const std::string& poses_file, const std::string& image_dir,
                                          const std::string& set_name);

struct PoseError {
  double rotation_deg = 0;  // infinity on failure
  double translation = 0;   // share of |T|; infinity on failure
  int num_matches = 0;
  int num_inliers = 0;
};

// Relative pose of two views from matched points (pixel-centre convention, original resolution).
// ransac_threshold_px: the inlier threshold in pixels of the images the matcher saw (scale = those pixels per original
// pixel), turned into normalised units by the mean focal length.
PoseError EstimatePoseError(const PosePair& pair, const std::vector<cv::Point2d>& points0,
                            const std::vector<cv::Point2d>& points1, double ransac_threshold_px, double scale);

// Rotation and translation errors of an estimate (t_hat of any length) against the ground truth.
void RelativePoseErrors(const cv::Matx33d& R_gt, const cv::Vec3d& t_gt, const cv::Matx33d& R_est,
                        const cv::Vec3d& t_est, double* rotation_deg, double* translation);

struct PoseMetrics {
  int num_pairs = 0;
  std::vector<double> rotation_success;     // at kRotationThresholds
  std::vector<double> translation_success;  // at kTranslationThresholds
  double mean_matches = 0, mean_inliers = 0;
};
inline const std::vector<double> kRotationThresholds = {1, 2, 5, 10};
inline const std::vector<double> kTranslationThresholds = {0.1, 0.25, 0.5};

PoseMetrics SummarisePose(const std::vector<PoseError>& errors);

// Symmetric epipolar distance of each match under the pair's ground-truth pose (F = K1^-T [t]x R K0^-1): the mean of
// each point's distance to the other's epipolar line, in pixels of the original resolution (pixel-centre convention;
// distortion ignored).
std::vector<double> EpipolarDistances(const PosePair& pair, const std::vector<cv::Point2d>& points0,
                                      const std::vector<cv::Point2d>& points1);

struct PosePairResult {
  PoseError error;
  std::vector<double> epipolar_px;  // per match, EpipolarDistances in pixels of the evaluated images
};

// The protocol for one method on a set: every image loaded at max_image_size (long side, intrinsics rescaled),
// method->Prepare(set_id, ...) once, then each pair matched and its pose estimated (ransac_px in evaluated pixels).
std::vector<PosePairResult> RunPosePairs(const std::vector<PosePair>& pairs, const std::string& set_id,
                                         int max_image_size, double ransac_px, EvalMethod* method);

}  // namespace superncn
