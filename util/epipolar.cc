#include "util/epipolar.h"

#include <cmath>
#include <stdexcept>

namespace superncn {
namespace {

Matrix3 Mul(const Matrix3& a, const Matrix3& b) {
  Matrix3 c{};
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j) c[3 * r + j] += a[3 * r + k] * b[3 * k + j];
    }
  }
  return c;
}

Matrix3 Transpose(const Matrix3& a) {
  Matrix3 t{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) t[3 * c + r] = a[3 * r + c];
  }
  return t;
}

}  // namespace

FundamentalMatrix FundamentalFromCameras(const StrechaCameraPose& a, const StrechaCameraPose& b) {
  const Matrix3 R = Mul(Transpose(b.camera_to_world), a.camera_to_world);
  const Vector3 d{a.centre[0] - b.centre[0], a.centre[1] - b.centre[1], a.centre[2] - b.centre[2]};
  if (std::hypot(d[0], d[1], d[2]) < 1e-12) {
    throw std::invalid_argument("FundamentalFromCameras: the two camera centres coincide");
  }
  const Matrix3& Rb = b.camera_to_world;  // t = R_b^T d
  const Vector3 t{Rb[0] * d[0] + Rb[3] * d[1] + Rb[6] * d[2], Rb[1] * d[0] + Rb[4] * d[1] + Rb[7] * d[2],
                  Rb[2] * d[0] + Rb[5] * d[1] + Rb[8] * d[2]};
  const Matrix3 t_cross{0, -t[2], t[1], t[2], 0, -t[0], -t[1], t[0], 0};
  const Matrix3 Ka_inv = Inverse(a.K), Kb_inv = Inverse(b.K);
  return Mul(Mul(Transpose(Kb_inv), Mul(t_cross, R)), Ka_inv);
}

FundamentalMatrix TransformFundamental(const FundamentalMatrix& F, const Homography& Ma, const Homography& Mb) {
  return Mul(Mul(Transpose(Inverse(Mb)), F), Inverse(Ma));
}

FundamentalMatrix SwapViews(const FundamentalMatrix& F) { return Transpose(F); }

double EpipolarLineDistance(const FundamentalMatrix& F, double x_a, double y_a, double x_b, double y_b) {
  const double l0 = F[0] * x_a + F[1] * y_a + F[2], l1 = F[3] * x_a + F[4] * y_a + F[5],
               l2 = F[6] * x_a + F[7] * y_a + F[8];
  return std::abs(l0 * x_b + l1 * y_b + l2) / std::max(std::hypot(l0, l1), 1e-300);
}

}  // namespace superncn
