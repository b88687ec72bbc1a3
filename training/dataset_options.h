// Where stage 1's images come from and how its pairs are drawn: plain options, no OpenCV (the libtorch-only trainer
// reads the crop size, warps and synthetic-domain share from them too).
#pragma once

#include <string>
#include <vector>

#include "training/homography.h"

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
  // A trained SuperNCN model whose adapted keypoint map labels the images instead of Shi-Tomasi ("": Shi-Tomasi).
  std::string teacher_model;
  // Probability that the warped image of a photo pair gets a synthetic night / fog / snow condition.
  double synthetic_domain_probability = 0.6;
  // Random warp of the pairs.
  HomographyOptions homography;

  bool Check() const;
};

}  // namespace superncn
