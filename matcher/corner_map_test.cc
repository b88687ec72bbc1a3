#include "matcher/corner_map.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace superncn {
namespace {

// A white square on black: its four corners are the only corners.
cv::Mat SquareImage() {
  cv::Mat image(96, 128, CV_32F, cv::Scalar(0));
  cv::rectangle(image, cv::Rect(40, 30, 40, 30), cv::Scalar(1), cv::FILLED);
  return image;
}

cv::Point ArgMax(const cv::Mat& map) {
  cv::Point at;
  cv::minMaxLoc(map, nullptr, nullptr, nullptr, &at);
  return at;
}

bool NearACorner(cv::Point p) {
  for (const cv::Point c : {cv::Point(40, 30), cv::Point(79, 30), cv::Point(40, 59), cv::Point(79, 59)}) {
    if (std::abs(p.x - c.x) <= 2 && std::abs(p.y - c.y) <= 2) return true;
  }
  return false;
}

TEST(CornerMap, ShiTomasiPeaksAtTheCornersNotOnTheEdges) {
  const cv::Mat image = SquareImage();
  const cv::Mat response = ShiTomasiResponse(image);
  ASSERT_EQ(response.size(), image.size());
  EXPECT_TRUE(NearACorner(ArgMax(response))) << ArgMax(response);
  const float corner = response.at<float>(ArgMax(response));
  EXPECT_LT(response.at<float>(30, 60), 0.05f * corner);  // the middle of the top edge
  EXPECT_EQ(response.at<float>(5, 5), 0.0f);              // flat
}

TEST(CornerMap, KeypointMapIsNormalisedAndAdaptationKeepsTheCorners) {
  const cv::Mat image = SquareImage();
  for (int warps : {0, 4}) {
    const cv::Mat map = ShiTomasiKeypointMap(image, warps, /*seed=*/0);
    double lo = 0, hi = 0;
    cv::minMaxLoc(map, &lo, &hi);
    EXPECT_FLOAT_EQ(static_cast<float>(hi), 1.0f) << warps;
    EXPECT_GE(lo, -1e-6) << warps;
    EXPECT_TRUE(NearACorner(ArgMax(map))) << warps << ": " << ArgMax(map);
  }
  const cv::Mat a = ShiTomasiKeypointMap(image, 4, 7), b = ShiTomasiKeypointMap(image, 4, 7);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "the same seed gives the same map";
}

TEST(CornerMap, FlatImageGivesAZeroMap) {
  const cv::Mat map = ShiTomasiKeypointMap(cv::Mat(32, 32, CV_32F, cv::Scalar(0.5)), 0, 0);
  EXPECT_EQ(cv::countNonZero(map), 0);
}

TEST(CornerMap, DetectorNamesRoundTripAndATypoListsThem) {
  for (const auto& [name, detector] : KeypointDetectorChoices()) {
    EXPECT_EQ(ParseKeypointDetector(name), detector);
    EXPECT_EQ(KeypointDetectorName(detector), name);
  }
  try {
    ParseKeypointDetector("harris");
    ADD_FAILURE() << "an unknown detector was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("shi_tomasi"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace superncn
