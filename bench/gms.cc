#include "bench/gms.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace superncn {

void GmsOptions::Check() const {
  if (grid_size < 2) throw std::invalid_argument("GmsOptions::grid_size must be >= 2");
  if (!(threshold_factor > 0)) throw std::invalid_argument("GmsOptions::threshold_factor must be > 0");
}

std::vector<int> FilterMatchesGms(const cv::Size& size1, const cv::Size& size2, const std::vector<cv::KeyPoint>& kp1,
                                  const std::vector<cv::KeyPoint>& kp2, const std::vector<cv::DMatch>& matches,
                                  const GmsOptions& options) {
  options.Check();
  const int g = options.grid_size;
  std::vector<bool> inlier(matches.size(), false);
  // Four grids shifted by half a cell, as in the paper, so that matches near cell borders are judged fairly.
  for (int shift = 0; shift < 4; ++shift) {
    const double sx = (shift & 1) ? 0.5 : 0.0, sy = (shift & 2) ? 0.5 : 0.0;
    auto cell = [&](const cv::Point2f& p, const cv::Size& size, bool shifted) {
      const double fx = p.x / size.width * g + (shifted ? sx : 0), fy = p.y / size.height * g + (shifted ? sy : 0);
      const int cx = std::clamp(static_cast<int>(fx), 0, g), cy = std::clamp(static_cast<int>(fy), 0, g);
      return cy * (g + 1) + cx;  // g + 1 columns hold the shifted border cells
    };
    const int n_cells = (g + 1) * (g + 1);
    // Left cell -> right cell -> count, and the left cell and right cell of each match.
    std::vector<std::map<int, int>> motion(n_cells);
    std::vector<int> left(matches.size()), right(matches.size());
    std::vector<int> features_in_left(n_cells, 0);
    for (size_t i = 0; i < matches.size(); ++i) {
      left[i] = cell(kp1[matches[i].queryIdx].pt, size1, true);
      right[i] = cell(kp2[matches[i].trainIdx].pt, size2, false);
      ++motion[left[i]][right[i]];
      ++features_in_left[left[i]];
    }
    // For each left cell: its best right cell and whether the 3x3 neighbourhood supports that motion.
    std::vector<int> best_right(n_cells, -1);
    std::vector<bool> supported(n_cells, false);
    for (int c = 0; c < n_cells; ++c) {
      if (motion[c].empty()) continue;
      const auto best = std::max_element(motion[c].begin(), motion[c].end(),
                                         [](const auto& a, const auto& b) { return a.second < b.second; });
      best_right[c] = best->first;
      const int lx = c % (g + 1), ly = c / (g + 1), rx = best->first % (g + 1), ry = best->first / (g + 1);
      int support = 0, neighbourhood_features = 0;
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nlx = lx + dx, nly = ly + dy, nrx = rx + dx, nry = ry + dy;
          if (nlx < 0 || nly < 0 || nlx > g || nly > g) continue;
          const int nl = nly * (g + 1) + nlx;
          neighbourhood_features += features_in_left[nl];
          if (nrx < 0 || nry < 0 || nrx > g || nry > g) continue;
          const auto it = motion[nl].find(nry * (g + 1) + nrx);
          if (it != motion[nl].end()) support += it->second;
        }
      }
      const double threshold = options.threshold_factor * std::sqrt(neighbourhood_features / 9.0);
      supported[c] = support > threshold;
    }
    for (size_t i = 0; i < matches.size(); ++i) {
      if (supported[left[i]] && best_right[left[i]] == right[i]) inlier[i] = true;
    }
  }
  std::vector<int> kept;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (inlier[i]) kept.push_back(static_cast<int>(i));
  }
  return kept;
}

}  // namespace superncn
