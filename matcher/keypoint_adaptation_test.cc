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
    // The image centre moves by at most the shift (5 %), and the warp is not degenerate.
    const cv::Vec3d centre = H * cv::Vec3d(79.5, 59.5, 1);
    EXPECT_NEAR(centre[0] / centre[2], 79.5, 0.05 * 160 + 1);
    EXPECT_NEAR(centre[1] / centre[2], 59.5, 0.05 * 120 + 1);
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
  const double first[9] = {1.1617398729719006,     -0.02664454219450348,   -95.272684656500587,
                           0.073818182026651011,   1.1505793922911285,     -152.04718196454007,
                           3.5794561998982985e-05, 3.4725173738433122e-05, 0.95278691714488217};
  const double last[9] = {1.1727288965069171,     0.22163597497249654,     -279.47847011523072,
                          -0.23858767094649708,   1.1423257376623166,      141.40896449345695,
                          1.5314003235352381e-05, -3.2909041371414486e-05, 1.0053792460677282};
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
