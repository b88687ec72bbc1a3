// The reconstruction protocol: one image collection through `superncn_colmap_match --reconstruct` (its library
// function, RunMatchPipeline) and through COLMAP's own SIFT pipeline (feature_extractor, matcher, mapper), both at the
// same max_image_size and with the same pairing; registered images, 3D points, track length, reprojection error, time,
// and, where ground-truth camera centres exist, the centre error after a similarity alignment.
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "colmap_db/pairs.h"
#include "matcher/superncn_matcher.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

struct CollectionSpec {
  std::string name;                                  // "sfm/hloc_sacre_coeur"
  std::string image_path;                            // image folder
  ImagePairing pairing = ImagePairing::kExhaustive;  // or sequential
  int sequential_overlap = 3;                        // neighbours per image for sequential pairing
  std::map<std::string, cv::Vec3d> centres;          // ground-truth camera centres by image name (may be empty)
};

struct ReconstructionResult {
  std::string collection, method;
  int num_images = 0;
  bool ok = false;    // the mapper built a model
  std::string error;  // why not
  int registered = 0, points = 0;
  double track_length = 0, reprojection_error = 0;
  double seconds = 0;
  int aligned = 0;                                          // registered images with ground truth
  double centre_error_mean = -1, centre_error_median = -1;  // after the similarity alignment; -1: no ground truth
};

struct ReconstructionEvalOptions {
  // Long side both pipelines extract at.
  int max_image_size = 640;
  // SuperNCN checkpoint ("" = the installed default).
  std::string weights;
  // CPU threads.
  int num_threads = 2;
  // The SuperNCN pipeline's keypoint refinement (its method is reported as "superncn_refined" when enabled).
  KeypointAdjustmentOptions refinement;
  // The SuperNCN pipeline's matcher, but for its max_image_size and num_threads (the fields above).
  SuperNCNMatcherOptions matcher;

  void Check() const;
};

ReconstructionResult ReconstructWithSuperNCN(const CollectionSpec& spec, const std::string& work_dir,
                                             const ReconstructionEvalOptions& options);
ReconstructionResult ReconstructWithColmapSift(const CollectionSpec& spec, const std::string& work_dir,
                                               const ReconstructionEvalOptions& options);

// Camera centres (C = -R^T t) by image name from a COLMAP text model's images.txt.
std::map<std::string, cv::Vec3d> ReadModelCentres(const std::string& images_txt);
// Similarity-aligns estimated centres to the ground truth (Umeyama, with scale) over the common names and returns the
// per-image distances; fewer than 3 common images: empty.
std::vector<double> AlignedCentreErrors(const std::map<std::string, cv::Vec3d>& estimated,
                                        const std::map<std::string, cv::Vec3d>& ground_truth);

}  // namespace superncn
