#include "matcher/corner_map.h"

#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "matcher/keypoint_adaptation.h"

namespace superncn {

const ChoiceTable<KeypointDetector>& KeypointDetectorChoices() {
  static const ChoiceTable<KeypointDetector> kChoices = {
      {"network", KeypointDetector::kNetwork},
      {"shi_tomasi", KeypointDetector::kShiTomasi},
      {"network_x_shi_tomasi", KeypointDetector::kNetworkTimesShiTomasi}};
  return kChoices;
}

KeypointDetector ParseKeypointDetector(const std::string& name) {
  return ParseChoice(KeypointDetectorChoices(), "keypoint detector", name);
}

std::string KeypointDetectorName(KeypointDetector detector) {
  return ChoiceName(KeypointDetectorChoices(), "keypoint detector", detector);
}

cv::Mat ShiTomasiResponse(const cv::Mat& image) {
  if (image.empty() || image.type() != CV_32F) throw std::invalid_argument("ShiTomasiResponse needs a CV_32F image");
  cv::Mat response;
  cv::cornerMinEigenVal(image, response, 3, 3);
  return response;
}

cv::Mat ShiTomasiKeypointMap(const cv::Mat& image, int warps, unsigned seed) {
  cv::Mat map = ShiTomasiResponse(image);
  if (warps > 0) {
    map = AdaptedMap(image, map, AdaptationHomographies(warps, image.cols, image.rows, seed), ShiTomasiResponse,
                     AdaptationBorder::kReflect);
  }
  double max_value = 0;
  cv::minMaxLoc(map, nullptr, &max_value);
  if (max_value > 0) map /= max_value;
  return map;
}

}  // namespace superncn
