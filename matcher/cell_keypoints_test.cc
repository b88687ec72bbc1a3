#include "matcher/cell_keypoints.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace superncn {
namespace {

TEST(CellKeypoints, SelectsTheArgmaxOfEachQuadrant) {
  const int H = 32, W = 48;
  std::vector<float> prob(H * W, 0.001f);
  prob[3 * W + 5] = 0.9f;    // cell (0,0), quadrant 0
  prob[12 * W + 13] = 0.8f;  // cell (0,0), quadrant 3
  prob[20 * W + 40] = 0.7f;  // cell (1,2), quadrant 1
  const CellKeypoints k = SelectCellKeypoints(prob, H, W, 0.0f);
  EXPECT_EQ(k.size(), 4 * 2 * 3);
  EXPECT_EQ(k.xy[0], 5);
  EXPECT_EQ(k.xy[1], 3);
  EXPECT_EQ(k.xy[2 * 3], 13);
  EXPECT_EQ(k.xy[2 * 3 + 1], 12);
  const CellKeypoints strict = SelectCellKeypoints(prob, H, W, 0.5f);
  EXPECT_EQ(strict.size(), 3);
  EXPECT_EQ(strict.by_cell[1 * 3 + 2].size(), 1u);
}

// One broad peak near a quadrant border: without NMS every quadrant's argmax lies on the peak's flank at the border
// nearest it (where the fixed grid, not the scene, puts it); with NMS only the peak itself is a keypoint.
TEST(CellKeypoints, NmsKeepsOnlyLocalMaxima) {
  const int H = 16, W = 16;
  std::vector<float> prob(H * W);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) prob[y * W + x] = 0.5f * std::exp(-((x - 7) * (x - 7) + (y - 3) * (y - 3)) / 18.0f);
  }
  const CellKeypoints plain = SelectCellKeypoints(prob, H, W, 0.0f);
  ASSERT_EQ(plain.size(), 4);
  EXPECT_EQ(plain.xy[2 * 1], 8);  // quadrant 1's argmax: the border column next to the peak
  EXPECT_EQ(plain.xy[2 * 1 + 1], 3);
  const CellKeypoints nms = SelectCellKeypoints(prob, H, W, 0.0f, SubpixelMethod::kNone, 2);
  ASSERT_EQ(nms.size(), 1);
  EXPECT_EQ(nms.xy[0], 7);
  EXPECT_EQ(nms.xy[1], 3);
  // A second peak 3 px from the first survives radius 2, not radius 3.
  prob[3 * W + 10] = 0.6f;
  EXPECT_EQ(SelectCellKeypoints(prob, H, W, 0.0f, SubpixelMethod::kNone, 2).size(), 2);
  const CellKeypoints wide = SelectCellKeypoints(prob, H, W, 0.0f, SubpixelMethod::kNone, 3);
  ASSERT_EQ(wide.size(), 1);
  EXPECT_EQ(wide.xy[0], 10);
  EXPECT_THROW(SelectCellKeypoints(prob, H, W, 0.0f, SubpixelMethod::kNone, 9), std::invalid_argument);
}

// A Gaussian peak centred between pixels: the parabola on the log-probabilities finds its centre exactly, the 3x3
// centroid moves towards it, and a refined keypoint never leaves its pixel's half-pixel neighbourhood.
TEST(CellKeypoints, RefinesKeypointsToTheSubPixelPeak) {
  const int H = 16, W = 16;
  const float cx = 5.3f, cy = 9.8f;
  std::vector<float> prob(H * W);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) prob[y * W + x] = 0.5f * std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / 2.0f);
  }
  const CellKeypoints plain = SelectCellKeypoints(prob, H, W, 0.1f);
  const CellKeypoints parabola = SelectCellKeypoints(prob, H, W, 0.1f, SubpixelMethod::kParabola);
  const CellKeypoints centroid = SelectCellKeypoints(prob, H, W, 0.1f, SubpixelMethod::kCentroid);
  ASSERT_EQ(plain.size(), 1);  // only the quadrant holding the peak passes the threshold
  ASSERT_EQ(parabola.size(), 1);
  EXPECT_EQ(plain.xy[0], 5);
  EXPECT_EQ(plain.xy[1], 10);
  EXPECT_NEAR(parabola.xy[0], cx, 1e-3);
  EXPECT_NEAR(parabola.xy[1], cy, 1e-3);
  EXPECT_LT(std::abs(centroid.xy[0] - cx), std::abs(plain.xy[0] - cx));
  EXPECT_LT(std::abs(centroid.xy[1] - cy), std::abs(plain.xy[1] - cy));
  EXPECT_EQ(ParseSubpixelMethod("parabola"), SubpixelMethod::kParabola);
  EXPECT_THROW(ParseSubpixelMethod("bicubic"), std::invalid_argument);
}

// Image B is image A shifted right by one cell (16 px): keypoints and their descriptors move with it.

TEST(CellKeypoints, ParsesEachRefinementAndNamesTheChoicesOnATypo) {
  EXPECT_EQ(ParseSubpixelMethod("none"), SubpixelMethod::kNone);
  EXPECT_EQ(ParseSubpixelMethod("parabola"), SubpixelMethod::kParabola);
  EXPECT_EQ(ParseSubpixelMethod("centroid"), SubpixelMethod::kCentroid);
  try {
    ParseSubpixelMethod("parabol");
    FAIL() << "no error for a typo";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("parabola"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace superncn
