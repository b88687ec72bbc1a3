#include "matcher/keypoint_adaptation.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "util/homography.h"

namespace superncn {

std::vector<cv::Matx33d> AdaptationHomographies(int num_warps, int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  return DrawAdaptationHomographies(&rng, num_warps, width, height);
}

std::vector<cv::Matx33d> DrawAdaptationHomographies(std::mt19937* rng, int num_warps, int width, int height) {
  if (num_warps < 0 || width < 1 || height < 1) {
    throw std::invalid_argument("AdaptationHomographies: needs num_warps >= 0 and a non-empty image");
  }
  std::vector<cv::Matx33d> out;
  for (int i = 0; i < num_warps; ++i) {
    out.emplace_back(RandomHomography(rng, width, height, AdaptationHomographyOptions()).data());
  }
  return out;
}

cv::Mat AdaptedMap(const cv::Mat& image, const cv::Mat& map, const std::vector<cv::Matx33d>& homographies,
                   const std::function<cv::Mat(const cv::Mat&)>& map_of, AdaptationBorder border) {
  if (image.empty() || image.type() != CV_32F) throw std::invalid_argument("AdaptedMap needs a CV_32F image");
  const auto checked = [&](const cv::Mat& map) {
    if (map.type() != CV_32F || map.size() != image.size()) {
      throw std::invalid_argument("AdaptedMap: the maps must be CV_32F of the image's size");
    }
    return map;
  };
  cv::Mat sum = checked(map).clone();
  cv::Mat count(image.size(), CV_32F, cv::Scalar(1));
  // Pixels of a warp that count: inside it with a margin of 8 px, since the network sees the black border as an edge.
  cv::Mat inside(image.size(), CV_32F, cv::Scalar(0));
  const int m = std::min({8, image.cols / 4, image.rows / 4});
  inside(cv::Rect(m, m, image.cols - 2 * m, image.rows - 2 * m)).setTo(1);
  for (const auto& H : homographies) {
    cv::Mat warped, back, seen;
    cv::warpPerspective(image, warped, H, image.size(), cv::INTER_LINEAR,
                        border == AdaptationBorder::kBlack ? cv::BORDER_CONSTANT : cv::BORDER_REFLECT, cv::Scalar(0));
    const cv::Mat warped_map = checked(map_of(warped));
    // back(x) = warped_map(H x): WARP_INVERSE_MAP samples the source at H applied to each destination pixel.
    cv::warpPerspective(warped_map, back, H, image.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                        cv::Scalar(0));
    // The image pixels whose warped position counts.
    cv::warpPerspective(inside, seen, H, image.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP, cv::BORDER_CONSTANT,
                        cv::Scalar(0));
    sum += back.mul(seen);
    count += seen;
  }
  cv::Mat out;
  cv::divide(sum, count, out);
  return out;
}

}  // namespace superncn
