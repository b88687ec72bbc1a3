#include "matcher/keypoint_adaptation.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>

#include "matcher/coordinates.h"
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
                   const std::function<cv::Mat(const cv::Mat&)>& map_of, AdaptationBorder border, cv::Size warp_size) {
  if (image.empty() || image.type() != CV_32F) throw std::invalid_argument("AdaptedMap needs a CV_32F image");
  if (warp_size.empty()) warp_size = image.size();
  const auto checked = [](const cv::Mat& m, cv::Size size) {
    if (m.type() != CV_32F || m.size() != size) {
      throw std::invalid_argument("AdaptedMap: the map must be CV_32F of the image's size, a warp's of the warp's");
    }
    return m;
  };
  cv::Mat sum = checked(map, image.size()).clone();
  cv::Mat count(image.size(), CV_32F, cv::Scalar(1));
  // Pixels of a warp that count: inside it with a margin of 8 px, since the network sees the black border as an edge.
  cv::Mat inside(warp_size, CV_32F, cv::Scalar(0));
  const int m = std::min({8, warp_size.width / 4, warp_size.height / 4});
  inside(cv::Rect(m, m, warp_size.width - 2 * m, warp_size.height - 2 * m)).setTo(1);
  const cv::Matx33d scaling = GridScaling(image.size(), warp_size);
  for (const auto& H : homographies) {
    const cv::Matx33d to_warp = scaling * H;
    cv::Mat warped, back, seen;
    cv::warpPerspective(image, warped, to_warp, warp_size, cv::INTER_LINEAR,
                        border == AdaptationBorder::kBlack ? cv::BORDER_CONSTANT : cv::BORDER_REFLECT, cv::Scalar(0));
    const cv::Mat warped_map = checked(map_of(warped), warp_size);
    // back(x) = warped_map(to_warp x): WARP_INVERSE_MAP samples the source at the matrix applied to each destination.
    cv::warpPerspective(warped_map, back, to_warp, image.size(), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                        cv::BORDER_CONSTANT, cv::Scalar(0));
    // The image pixels whose warped position counts.
    cv::warpPerspective(inside, seen, to_warp, image.size(), cv::INTER_NEAREST | cv::WARP_INVERSE_MAP,
                        cv::BORDER_CONSTANT, cv::Scalar(0));
    sum += back.mul(seen);
    count += seen;
  }
  cv::Mat out;
  cv::divide(sum, count, out);
  return out;
}

}  // namespace superncn
