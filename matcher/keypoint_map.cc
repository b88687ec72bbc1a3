#include "matcher/keypoint_map.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "matcher/keypoint_adaptation.h"

namespace superncn {

cv::Mat KeypointProbabilityMap(FeatureNetwork& features, const cv::Mat& image, int warps, unsigned seed,
                               const torch::Tensor& logits) {
  if (image.empty() || image.type() != CV_32F || image.cols % 16 || image.rows % 16) {
    throw std::invalid_argument("KeypointProbabilityMap needs a CV_32F image with sides that are multiples of 16");
  }
  torch::NoGradGuard no_grad;
  const int H = image.rows, W = image.cols;
  const torch::Device device = features->parameters().front().device();
  const auto map_of_logits = [H, W](const torch::Tensor& l) {
    CheckShape(l, {1, 65, H / 8, W / 8}, "KeypointProbabilityMap logits");
    const torch::Tensor p = KeypointLogitsToProbability(l).view({H, W}).contiguous().cpu();
    return cv::Mat(H, W, CV_32F, p.data_ptr<float>()).clone();
  };
  const auto map_of = [&](const cv::Mat& im) {
    const cv::Mat contiguous = im.isContinuous() ? im : im.clone();
    const torch::Tensor t = torch::from_blob(contiguous.data, {1, 1, H, W}, torch::kFloat).to(device);
    return map_of_logits(features->keypoint_logits(t));
  };
  const cv::Mat map = logits.defined() ? map_of_logits(logits) : map_of(image);
  if (warps <= 0) return map;
  return AdaptedMap(image, map, AdaptationHomographies(warps, W, H, seed), map_of);
}

cv::Mat DetectorKeypointMap(FeatureNetwork& features, const cv::Mat& image, KeypointDetector detector, int warps,
                            const torch::Tensor& logits) {
  if (detector == KeypointDetector::kShiTomasi) return ShiTomasiKeypointMap(image, warps, /*seed=*/0);
  cv::Mat map = KeypointProbabilityMap(features, image, warps, /*seed=*/0, logits);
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
