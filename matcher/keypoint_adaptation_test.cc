#include "matcher/keypoint_adaptation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace superncn {
namespace {

// A smooth test image: a few Gaussian blobs.
cv::Mat Blobs(int width, int height) {
  cv::Mat image(height, width, CV_32F, cv::Scalar(0));
  for (const cv::Point p : {cv::Point(40, 30), cv::Point(90, 70), cv::Point(130, 40)}) {
    cv::circle(image, p, 3, cv::Scalar(1), cv::FILLED);
  }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 4);
  return image;
}

TEST(KeypointAdaptation, HomographiesAreSeededAndMild) {
  const auto a = AdaptationHomographies(6, 160, 120, 3), b = AdaptationHomographies(6, 160, 120, 3);
  const auto c = AdaptationHomographies(6, 160, 120, 4);
  ASSERT_EQ(a.size(), 6u);
  EXPECT_EQ(cv::norm(a[5] - b[5]), 0.0);
  EXPECT_GT(cv::norm(a[0] - c[0]), 1e-3);
  for (const auto& H : a) {
    // The image centre moves by at most the shift (5 %) and the corner moves (8 %), and the warp is not degenerate.
    const cv::Vec3d centre = H * cv::Vec3d(79.5, 59.5, 1);
    EXPECT_NEAR(centre[0] / centre[2], 79.5, 0.13 * 160 + 1);
    EXPECT_NEAR(centre[1] / centre[2], 59.5, 0.13 * 120 + 1);
    EXPECT_GT(std::abs(cv::determinant(H)), 0.4);
  }
  EXPECT_TRUE(AdaptationHomographies(0, 160, 120, 3).empty());
  EXPECT_THROW(AdaptationHomographies(-1, 160, 120, 3), std::invalid_argument);
}

// Golden values: the shipped keypoints come from these seeded warps (8 at seed 0, as SuperNCNMatcher draws them for a
// 1600 x 1072 image). A change of the generator changes every model card number: rerun the reports with it.
TEST(KeypointAdaptation, TheShippedWarpsStayTheSame) {
  const auto warps = AdaptationHomographies(8, 1600, 1072, 0);
  ASSERT_EQ(warps.size(), 8u);
  const double first[9] = {1.0815667200007533,      -0.20213809319127934,    20.881414758107471,
                           -0.0030733789388071977,  1.013848961187136,       -9.0889543076325054,
                           -6.2824256102820397e-06, -3.9029305680551355e-05, 1};
  const double last[9] = {0.77363565835599868,     -0.24888302070977728,    189.13864944392481,
                          0.092684536718269248,    0.92810177974036245,     -78.19279826877667,
                          -5.9097206118782185e-05, -3.3703110541804625e-05, 1};
  for (int k = 0; k < 9; ++k) {
    EXPECT_NEAR(warps[0].val[k], first[k], 1e-12 * std::max(1.0, std::abs(first[k]))) << k;
    EXPECT_NEAR(warps[7].val[k], last[k], 1e-12 * std::max(1.0, std::abs(last[k]))) << k;
  }
}

TEST(KeypointAdaptation, AnEquivariantMapIsKeptAndWarpsAreUndoneExactly) {
  // A map that follows the scene (here the image itself) comes back unchanged away from the borders: each warp is
  // warped back to the image's frame, not to the warp's.
  const cv::Mat image = Blobs(160, 120);
  const auto warps = AdaptationHomographies(8, 160, 120, 0);
  int calls = 0;
  const cv::Mat adapted = AdaptedMap(image, image, warps, [&](const cv::Mat& warped) {
    ++calls;
    return warped.clone();
  });
  EXPECT_EQ(calls, 8);
  const cv::Rect interior(30, 25, 100, 70);
  EXPECT_LT(cv::norm(adapted(interior) - image(interior), cv::NORM_INF), 0.02);
  // Had the warps not been undone, the blobs would be smeared over the warps' shifts.
  cv::Mat forward_sum = image.clone();
  for (const auto& H : warps) {
    cv::Mat w;
    cv::warpPerspective(image, w, H, image.size());
    forward_sum += w;
  }
  EXPECT_GT(cv::norm(forward_sum(interior) / 9.0 - image(interior), cv::NORM_INF), 0.1);
}

TEST(KeypointAdaptation, WarpsAtASmallerSizeAreUndoneOntoTheImage) {
  // The same equivariant map with every warp rendered at half the image's sides: each comes back onto the image's
  // grid (the blobs are smooth, so half the resolution keeps them), and map_of sees the warp's size.
  const cv::Mat image = Blobs(160, 120);
  const cv::Mat adapted = AdaptedMap(
      image, image, AdaptationHomographies(8, 160, 120, 0),
      [&](const cv::Mat& warped) {
        EXPECT_EQ(warped.size(), cv::Size(80, 60));
        return warped.clone();
      },
      AdaptationBorder::kBlack, cv::Size(80, 60));
  const cv::Rect interior(30, 25, 100, 70);
  EXPECT_LT(cv::norm(adapted(interior) - image(interior), cv::NORM_INF), 0.03);
  EXPECT_THROW(AdaptedMap(
                   image, image, AdaptationHomographies(1, 160, 120, 0),
                   [](const cv::Mat& warped) { return cv::Mat(warped.rows * 2, warped.cols * 2, CV_32F); },
                   AdaptationBorder::kBlack, cv::Size(80, 60)),
               std::invalid_argument);
}

TEST(KeypointAdaptation, AMapTiedToTheImageGridIsAveragedAway) {
  // A map that marks the same pixel whatever the image shows (a product of the grid, not the scene) is diluted by
  // the warps, which move it.
  const cv::Mat image = Blobs(160, 120);
  cv::Mat grid_peak(image.size(), CV_32F, cv::Scalar(0));
  grid_peak.at<float>(60, 80) = 1;
  const cv::Mat adapted = AdaptedMap(image, grid_peak, AdaptationHomographies(8, 160, 120, 0),
                                     [&](const cv::Mat&) { return grid_peak.clone(); });
  EXPECT_LT(adapted.at<float>(60, 80), 0.5);
}

TEST(KeypointAdaptation, RefusesMapsOfAnotherSize) {
  const cv::Mat image = Blobs(160, 120);
  EXPECT_THROW(AdaptedMap(image, image, AdaptationHomographies(1, 160, 120, 0),
                          [](const cv::Mat&) { return cv::Mat(10, 10, CV_32F, cv::Scalar(0)); }),
               std::invalid_argument);
  EXPECT_THROW(AdaptedMap(cv::Mat(), image, {}, [](const cv::Mat& m) { return m; }), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
