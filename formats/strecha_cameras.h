// The camera files of a strecha-layout scene (train/multiview's copies and eval/strecha): the one reader of that
// format, for the trainer's multi-view pairs and the evaluation's poses.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "util/epipolar.h"

namespace superncn {

// The views of a scene (images/NNNN.jpg, <cameras_folder>/NNNN.jpg.camera: K, 3 zeros, R camera-to-world, C, w h)
// as (image path, camera), sorted by name. eval/strecha names the folder gt_dense_cameras, train/multiview's copies
// name it cameras; images_folder images_2048 holds entry-P10's full-resolution views. Throws InputFileError naming
// the file that is missing or short.
std::vector<std::pair<std::string, StrechaCameraPose>> ReadStrechaScene(const std::string& scene_dir,
                                                                        const std::string& cameras_folder = "cameras",
                                                                        const std::string& images_folder = "images");

}  // namespace superncn
