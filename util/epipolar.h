// Two-view epipolar geometry of calibrated cameras (training on real viewpoint change, the evaluation's poses):
// plain 3x3 matrices as util/homography.h, no OpenCV, so the libtorch-only trainer has it too.
#pragma once

#include <array>

#include "util/homography.h"

namespace superncn {

// Row-major 3x3 fundamental matrix of a pair: x_b^T F x_a = 0 for pixel centres at integers (homogeneous).
using FundamentalMatrix = std::array<double, 9>;
using Matrix3 = std::array<double, 9>;  // row-major
using Vector3 = std::array<double, 3>;

// A calibrated camera in strecha's convention: x_cam = R^T (X - C), pixel ~ K x_cam (R camera-to-world).
struct StrechaCameraPose {
  Matrix3 K{}, camera_to_world{};
  Vector3 centre{};
};

// F of the pair (A, B): F = K_b^-T [t]x R K_a^-1 with R = R_b^T R_a, t = R_b^T (C_a - C_b). Throws
// std::invalid_argument when the centres coincide (no epipolar geometry).
FundamentalMatrix FundamentalFromCameras(const StrechaCameraPose& a, const StrechaCameraPose& b);

// F after both images are resampled: x'_a = Ma x_a, x'_b = Mb x_b (e.g. a resize and a crop) gives
// F' = Mb^-T F Ma^-1.
FundamentalMatrix TransformFundamental(const FundamentalMatrix& F, const Homography& Ma, const Homography& Mb);

// F of the pair taken the other way round, (B, A): its transpose.
FundamentalMatrix SwapViews(const FundamentalMatrix& F);

// Distance (px) of the point (x_b, y_b) of B to the epipolar line of (x_a, y_a) of A.
double EpipolarLineDistance(const FundamentalMatrix& F, double x_a, double y_a, double x_b, double y_b);

}  // namespace superncn
