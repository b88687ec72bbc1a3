#include "matcher/coordinates.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace superncn {
namespace {

TEST(Coordinates, ResizesToMultiplesOf16WithoutUpscaling) {
  const ResizeTransform t = MakeResizeTransform(1000, 750, 640);
  EXPECT_EQ(t.net_width, 640);
  EXPECT_EQ(t.net_height, 480);
  const ResizeTransform small = MakeResizeTransform(100, 70, 1024);
  EXPECT_EQ(small.net_width, 96);
  EXPECT_EQ(small.net_height, 64);
  EXPECT_THROW(MakeResizeTransform(0, 10, 640), std::invalid_argument);
}

TEST(Coordinates, RoundTripsAndUsesColmapsHalfPixelConvention) {
  const ResizeTransform t = MakeResizeTransform(1280, 960, 640);  // scale 0.5
  const cv::Point2d first = NetworkToColmap(t, {0, 0});
  EXPECT_DOUBLE_EQ(first.x, 1.0);  // network pixel 0 covers original pixels 0..1: centre at COLMAP x = 1
  const cv::Point2d x(123.25, 456.75);
  const cv::Point2d back = NetworkToColmap(t, ColmapToNetwork(t, x));
  EXPECT_NEAR(back.x, x.x, 1e-9);
  EXPECT_NEAR(back.y, x.y, 1e-9);
}

TEST(Coordinates, ABrightBlockKeepsItsColmapPositionThroughResize) {
  // A 2x2 block at original pixels 20..21 x 30..31 covers [20, 22) x [30, 32): its centre in COLMAP's convention is (21, 31).
  cv::Mat img(64, 96, CV_32F, cv::Scalar(0));
  img(cv::Rect(20, 30, 2, 2)).setTo(1.0);
  const ResizeTransform t = MakeResizeTransform(96, 64, 48);  // scale 0.5
  cv::Mat small;
  cv::resize(img, small, cv::Size(t.net_width, t.net_height), 0, 0, cv::INTER_AREA);
  cv::Point max_loc;
  cv::minMaxLoc(small, nullptr, nullptr, nullptr, &max_loc);
  const cv::Point2d p = NetworkToColmap(t, cv::Point2d(max_loc.x, max_loc.y));
  EXPECT_DOUBLE_EQ(p.x, 21.0);
  EXPECT_DOUBLE_EQ(p.y, 31.0);
}

}  // namespace
}  // namespace superncn
