#include "training/dataset_options.h"

#include <algorithm>
#include <stdexcept>

namespace superncn {

void DatasetOptions::Check() const {
  if (photo_dirs.empty() && webcam_dirs.empty() && multiview_dirs.empty()) {
    throw std::invalid_argument("DatasetOptions: no image folders");
  }
  if (multiview_probability < 0 || multiview_probability > 1) {
    throw std::invalid_argument("DatasetOptions::multiview_probability must be in [0, 1]");
  }
  if (multiview_max_gap < 1) throw std::invalid_argument("DatasetOptions::multiview_max_gap must be >= 1");
  if (validation_fraction < 0 || validation_fraction >= 1)
    throw std::invalid_argument("DatasetOptions::validation_fraction must be in [0, 1)");
  if (crop_width % 16 || crop_height % 16)
    throw std::invalid_argument("DatasetOptions: crop size must be multiples of 16");
  if (max_side < std::max(crop_width, crop_height))
    throw std::invalid_argument("DatasetOptions::max_side must be >= the crop");
  if (adaptation_warps < 0) throw std::invalid_argument("DatasetOptions::adaptation_warps must be >= 0");
  if (max_teacher_keypoints < 1) throw std::invalid_argument("DatasetOptions::max_teacher_keypoints must be >= 1");
}

}  // namespace superncn
