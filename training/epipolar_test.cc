#include "util/epipolar.h"

#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <random>

#include "training/losses.h"

namespace superncn {
namespace {

// A camera at `centre` rotated by `yaw` about the world's y axis (camera-to-world R), K of a 320 x 240 image.
StrechaCameraPose Camera(double yaw, const Vector3& centre) {
  StrechaCameraPose c;
  c.K = {300, 0, 159.5, 0, 310, 119.5, 0, 0, 1};
  c.camera_to_world = {std::cos(yaw), 0, std::sin(yaw), 0, 1, 0, -std::sin(yaw), 0, std::cos(yaw)};
  c.centre = centre;
  return c;
}

// Pixel (centres at integers) of world point X in camera c.
std::array<double, 2> Project(const StrechaCameraPose& c, const Vector3& X) {
  const Vector3 d{X[0] - c.centre[0], X[1] - c.centre[1], X[2] - c.centre[2]};
  const auto& R = c.camera_to_world;  // x_cam = R^T d
  const Vector3 x{R[0] * d[0] + R[3] * d[1] + R[6] * d[2], R[1] * d[0] + R[4] * d[1] + R[7] * d[2],
                  R[2] * d[0] + R[5] * d[1] + R[8] * d[2]};
  const auto& K = c.K;
  return {(K[0] * x[0] + K[1] * x[1] + K[2] * x[2]) / x[2], (K[4] * x[1] + K[5] * x[2]) / x[2]};
}

TEST(Epipolar, FundamentalFromCamerasHoldsForProjectedPoints) {
  const StrechaCameraPose a = Camera(0.0, {0, 0, 0}), b = Camera(0.3, {1.0, 0.2, 0.1});
  const FundamentalMatrix F = FundamentalFromCameras(a, b);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-2, 2), depth(4, 9);
  for (int i = 0; i < 50; ++i) {
    const Vector3 X{u(rng), u(rng), depth(rng)};
    const auto pa = Project(a, X), pb = Project(b, X);
    EXPECT_LT(EpipolarLineDistance(F, pa[0], pa[1], pb[0], pb[1]), 1e-6);
    EXPECT_LT(EpipolarLineDistance(SwapViews(F), pb[0], pb[1], pa[0], pa[1]), 1e-6);
    // A point off the line is as far as it was moved across it (the lines are not vertical here: check > 1 px).
    EXPECT_GT(EpipolarLineDistance(F, pa[0], pa[1], pb[0], pb[1] + 5), 1.0);
  }
  // Resampling both images (a crop and a scale) moves F with them.
  const Homography ma{0.5, 0, -0.25 - 10, 0, 0.5, -0.25 - 4, 0, 0, 1}, mb{0.5, 0, -0.25 - 3, 0, 0.5, -0.25, 0, 0, 1};
  const FundamentalMatrix Fc = TransformFundamental(F, ma, mb);
  const Vector3 X{0.3, -0.4, 6.0};
  const auto pa = Project(a, X), pb = Project(b, X);
  double ua = 0, va = 0, ub = 0, vb = 0;
  ASSERT_TRUE(ApplyHomography(ma, pa[0], pa[1], &ua, &va));
  ASSERT_TRUE(ApplyHomography(mb, pb[0], pb[1], &ub, &vb));
  EXPECT_LT(EpipolarLineDistance(Fc, ua, va, ub, vb), 1e-6);
  EXPECT_THROW(FundamentalFromCameras(a, a), std::invalid_argument);
}

TEST(Epipolar, NceLossRewardsDescriptorsOnTheLineOnly) {
  // B's grid 8 x 6 cells of 16 px; F of a pure sideways translation: the epipolar line of (x, y) is the row y.
  const FundamentalMatrix F{0, 0, 0, 0, 0, -1, 0, 1, 0};
  const int C = 32, h = 6, w = 8, cell = 16;
  torch::manual_seed(3);
  auto dB =
      torch::nn::functional::normalize(torch::randn({C, h, w}), torch::nn::functional::NormalizeFuncOptions().dim(0));
  // A query at the centre of row 2 whose descriptor equals B's cell (5, 2): on its line.
  const float row_y = 2 * cell + 7.5f;
  const auto on_line = dB.index({torch::indexing::Slice(), 2, 5}).reshape({1, C});
  const auto off_line = dB.index({torch::indexing::Slice(), 4, 5}).reshape({1, C});
  const double good = EpipolarNceLoss(on_line, {40.f, row_y}, dB, cell, F, 0.75 * cell, 0.1).item<double>();
  const double bad = EpipolarNceLoss(off_line, {40.f, row_y}, dB, cell, F, 0.75 * cell, 0.1).item<double>();
  EXPECT_LT(good, 0.5);
  EXPECT_GT(bad, good + 2.0);
  // A line that misses B's grid gives no query: 0.
  EXPECT_EQ(EpipolarNceLoss(on_line, {40.f, 500.f}, dB, cell, F, 0.75 * cell, 0.1).item<double>(), 0.0);
  EXPECT_THROW(EpipolarNceLoss(on_line, {40.f}, dB, cell, F, 0.75 * cell, 0.1), std::invalid_argument);
  // Both directions over cells: the identical map (every cell on its own row) beats a shuffled one.
  const double same = CellEpipolarNceLoss(dB, dB, cell, F, 0.1).item<double>();
  const double shuffled = CellEpipolarNceLoss(dB, dB.flip({1}), cell, F, 0.1).item<double>();
  EXPECT_LT(same, shuffled);
}

}  // namespace
}  // namespace superncn
