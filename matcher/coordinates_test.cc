#include "matcher/coordinates.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "tests/test_support.h"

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
  // A 2x2 block at original pixels 20..21 x 30..31 covers [20, 22) x [30, 32): its centre in COLMAP's convention is
  // (21, 31).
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

cv::Mat RandomImage(int w, int h) {
  cv::Mat img(h, w, CV_8UC1);
  cv::randu(img, 0, 256);
  return img;
}

// ToUpright turns a stored image upright exactly as OpenCV's imread does when it honours the EXIF tag.
TEST(ExifOrientation, ToUprightIsWhatImreadMakesOfTheTag) {
  testing::TempDir dir;
  std::vector<uchar> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", RandomImage(24, 16), jpeg));
  const std::string bytes(jpeg.begin(), jpeg.end());
  for (int orientation = 1; orientation <= 8; ++orientation) {
    const std::string path = dir.File("o" + std::to_string(orientation) + ".jpg");
    std::ofstream(path, std::ios::binary) << testing::WithExifOrientation(bytes, orientation);
    const cv::Mat stored = cv::imread(path, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
    const cv::Mat upright = cv::imread(path, cv::IMREAD_GRAYSCALE);
    ASSERT_EQ(stored.size(), cv::Size(24, 16));
    ASSERT_EQ(upright.size(), orientation >= 5 ? cv::Size(16, 24) : cv::Size(24, 16)) << orientation;
    EXPECT_EQ(cv::norm(ToUpright(stored, orientation), upright, cv::NORM_INF), 0) << orientation;
  }
}

// UprightToStored is the inverse of ToUpright's pixel map: each upright pixel centre lands on the stored pixel it came
// from, in COLMAP's convention.
TEST(ExifOrientation, UprightToStoredFindsEachPixelsSource) {
  const int w = 7, h = 5;
  const cv::Mat stored = RandomImage(w, h);
  for (int orientation = 1; orientation <= 8; ++orientation) {
    const cv::Mat upright = ToUpright(stored, orientation);
    for (int v = 0; v < upright.rows; ++v) {
      for (int u = 0; u < upright.cols; ++u) {
        const cv::Point2d p = UprightToStored(orientation, w, h, {u + 0.5, v + 0.5});
        const int x = static_cast<int>(std::floor(p.x)), y = static_cast<int>(std::floor(p.y));
        ASSERT_TRUE(x >= 0 && x < w && y >= 0 && y < h) << orientation;
        EXPECT_EQ(stored.at<uchar>(y, x), upright.at<uchar>(v, u)) << orientation << " at " << u << "," << v;
        EXPECT_DOUBLE_EQ(p.x - x, 0.5);  // a centre maps to a centre
      }
    }
  }
}

TEST(ViewTransform, EveryViewPixelMapsBackToItsSourceAndBlocksKeepTheirCentre) {
  const int w = 96, h = 64;
  for (int turns = 0; turns < 4; ++turns) {
    // At full scale each view pixel's centre maps to the centre of the image pixel it shows.
    const cv::Mat image = RandomImage(w, h);
    const ViewTransform turn{turns, 1.0};
    const cv::Mat view = ApplyViewTransform(image, turn);
    ASSERT_EQ(view.cols, turns % 2 ? h : w);
    for (int v = 0; v < view.rows; ++v) {
      for (int u = 0; u < view.cols; ++u) {
        const cv::Point2d p = ViewToImage(turn, w, h, {u + 0.5, v + 0.5});
        const int x = static_cast<int>(std::floor(p.x)), y = static_cast<int>(std::floor(p.y));
        ASSERT_TRUE(x >= 0 && x < w && y >= 0 && y < h) << turns;
        ASSERT_EQ(image.at<uchar>(y, x), view.at<uchar>(v, u)) << turns << " at " << u << "," << v;
        ASSERT_DOUBLE_EQ(p.x - x, 0.5);
      }
    }
    // Downscaled by 4: a bright 4x4 block becomes one view pixel, whose centre maps to the block's centre.
    cv::Mat block(h, w, CV_8U, cv::Scalar(0));
    block(cv::Rect(20, 8, 4, 4)).setTo(255);
    const ViewTransform small{turns, 0.25};
    const cv::Mat view_small = ApplyViewTransform(block, small);
    ASSERT_EQ(view_small.size(), cv::Size(turns % 2 ? h / 4 : w / 4, turns % 2 ? w / 4 : h / 4));
    cv::Point peak;
    cv::minMaxLoc(view_small, nullptr, nullptr, nullptr, &peak);
    const cv::Point2d centre = ViewToImage(small, w, h, {peak.x + 0.5, peak.y + 0.5});
    EXPECT_NEAR(centre.x, 22.0, 1e-9) << turns;
    EXPECT_NEAR(centre.y, 10.0, 1e-9) << turns;
  }
  EXPECT_THROW(ApplyViewTransform(RandomImage(w, h), ViewTransform{4, 1.0}), std::invalid_argument);
  EXPECT_THROW(ViewToImage(ViewTransform{0, 1.5}, w, h, {0, 0}), std::invalid_argument);
}

TEST(Coordinates, GridScalingMapsCornersOntoCornersAndCentresOntoCentres) {
  const cv::Matx33d S = GridScaling({160, 120}, {80, 60});
  const auto apply = [&](double x, double y) {
    const cv::Vec3d p = S * cv::Vec3d(x, y, 1);
    return cv::Point2d(p[0] / p[2], p[1] / p[2]);
  };
  // The image's corners (-0.5 and 159.5 / 119.5) onto the small grid's; the 2x2 block of pixels 0..1 onto pixel 0.
  EXPECT_NEAR(apply(-0.5, -0.5).x, -0.5, 1e-12);
  EXPECT_NEAR(apply(159.5, 119.5).x, 79.5, 1e-12);
  EXPECT_NEAR(apply(159.5, 119.5).y, 59.5, 1e-12);
  EXPECT_NEAR(apply(0.5, 0.5).x, 0.0, 1e-12);
  EXPECT_EQ(cv::norm(GridScaling({160, 120}, {160, 120}) - cv::Matx33d::eye()), 0.0);
  EXPECT_THROW(GridScaling({0, 120}, {80, 60}), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
