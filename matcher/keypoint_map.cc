#include "matcher/keypoint_map.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "matcher/keypoint_adaptation.h"

namespace superncn {

cv::Size WarpSizeOf(int width, int height, double warp_scale) {
  if (!(warp_scale > 0 && warp_scale <= 1)) throw std::invalid_argument("the warp scale must be in (0, 1]");
  const auto side = [warp_scale](int n) {
    return std::max(16, static_cast<int>(std::lround(n * warp_scale / 16)) * 16);
  };
  return {side(width), side(height)};
}

cv::Mat KeypointProbabilityMap(FeatureNetwork& features, const cv::Mat& image, int warps, unsigned seed,
                               const torch::Tensor& logits, double warp_scale) {
  if (image.empty() || image.type() != CV_32F || image.cols % 16 || image.rows % 16) {
    throw std::invalid_argument("KeypointProbabilityMap needs a CV_32F image with sides that are multiples of 16");
  }
  torch::NoGradGuard no_grad;
  const int H = image.rows, W = image.cols;
  const cv::Size warp_size = WarpSizeOf(W, H, warp_scale);
  const torch::Device device = features->parameters().front().device();
  const auto map_of_logits = [](const torch::Tensor& l, int h, int w) {
    CheckShape(l, {1, 65, h / 8, w / 8}, "KeypointProbabilityMap logits");
    const torch::Tensor p = KeypointLogitsToProbability(l).view({h, w}).contiguous().cpu();
    return cv::Mat(h, w, CV_32F, p.data_ptr<float>()).clone();
  };
  const auto map_of = [&](const cv::Mat& im) {
    const cv::Mat contiguous = im.isContinuous() ? im : im.clone();
    const torch::Tensor t = torch::from_blob(contiguous.data, {1, 1, im.rows, im.cols}, torch::kFloat).to(device);
    return map_of_logits(features->keypoint_logits(t), im.rows, im.cols);
  };
  const cv::Mat map = logits.defined() ? map_of_logits(logits, H, W) : map_of(image);
  if (warps <= 0) return map;
  return AdaptedMap(image, map, AdaptationHomographies(warps, W, H, seed), map_of, AdaptationBorder::kBlack, warp_size);
}

cv::Mat DetectorKeypointMap(FeatureNetwork& features, const cv::Mat& image, KeypointDetector detector, int warps,
                            const torch::Tensor& logits, double warp_scale) {
  if (detector == KeypointDetector::kShiTomasi) return ShiTomasiKeypointMap(image, warps, /*seed=*/0);
  cv::Mat map = KeypointProbabilityMap(features, image, warps, /*seed=*/0, logits, warp_scale);
  if (detector == KeypointDetector::kNetworkTimesShiTomasi) map = map.mul(ShiTomasiKeypointMap(image, warps, 0));
  return map;
}

void SuppressFlatRegions(const cv::Mat& image, float min_contrast, cv::Mat* prob) {
  if (image.type() != CV_32F || prob->type() != CV_32F || image.size() != prob->size()) {
    throw std::invalid_argument("SuppressFlatRegions needs a CV_32F image and map of the same size");
  }
  if (!(min_contrast > 0)) return;
  cv::Mat mean, mean_square;
  cv::boxFilter(image, mean, CV_32F, cv::Size(9, 9), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(image.mul(image), mean_square, CV_32F, cv::Size(9, 9), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  const float threshold = min_contrast / 255.0f;
  for (int y = 0; y < image.rows; ++y) {
    const float* m = mean.ptr<float>(y);
    const float* m2 = mean_square.ptr<float>(y);
    float* p = prob->ptr<float>(y);
    for (int x = 0; x < image.cols; ++x) {
      const float variance = m2[x] - m[x] * m[x];  // may round below 0 on a flat window
      if (variance < threshold * threshold) p[x] = -1.0f;
    }
  }
}

}  // namespace superncn
