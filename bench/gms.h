// Grid-based Motion Statistics (Bian et al., CVPR 2017): keeps the putative matches whose neighbourhood supports
// them. Debian's OpenCV has no xfeatures2d (matchGMS), so the baseline carries its own implementation of the
// published algorithm (no rotation / scale search, as the paper's default for these benchmarks).
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace superncn {

struct GmsOptions {
  // Grid cells per side.
  int grid_size = 20;
  // Threshold factor alpha: a cell pair is kept when its support exceeds alpha * sqrt(mean features per cell).
  double threshold_factor = 6.0;

  void Check() const;
};

// Returns the indices (into `matches`) of the matches GMS keeps.
std::vector<int> FilterMatchesGms(const cv::Size& size1, const cv::Size& size2, const std::vector<cv::KeyPoint>& kp1,
                                  const std::vector<cv::KeyPoint>& kp2, const std::vector<cv::DMatch>& matches,
                                  const GmsOptions& options);

}  // namespace superncn
