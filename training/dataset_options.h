// Where stage 1's images come from and how its pairs are drawn: plain options, no OpenCV (the libtorch-only trainer
// reads the crop size, warps and synthetic-domain share from them too).
#pragma once

#include <string>
#include <vector>

#include "util/homography.h"

namespace superncn {

struct DatasetOptions {
  // Folders of unrelated photos (searched recursively).
  std::vector<std::string> photo_dirs;
  // Folders of static cameras: one camera per folder.
  std::vector<std::string> webcam_dirs;
  // Multi-view scenes with ground-truth cameras in strecha's layout (images/NNNN.jpg, cameras/NNNN.jpg.camera), e.g.
  // train/multiview/strecha_castle-P30: pairs of real viewpoint change, supervised by their epipolar geometry.
  std::vector<std::string> multiview_dirs;
  // Share of the pairs drawn from the multi-view scenes (when there are any).
  double multiview_probability = 0.3;
  // A multi-view pair is two views at most this far apart in the scene's sorted image order (neighbouring views).
  int multiview_max_gap = 2;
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
  // A trained SuperNCN model whose adapted keypoint map labels the images instead of Shi-Tomasi ("": Shi-Tomasi).
  std::string teacher_model;
  // Probability that the warped image of a photo pair gets a synthetic night / fog / snow condition.
  double synthetic_domain_probability = 0.6;
  // Random warp of the pairs.
  HomographyOptions homography;

  void Check() const;
};

}  // namespace superncn
