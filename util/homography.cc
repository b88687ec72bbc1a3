#include "util/homography.h"

#include <cmath>
#include <stdexcept>
#include <utility>

namespace superncn {

Homography IdentityHomography() { return {1, 0, 0, 0, 1, 0, 0, 0, 1}; }

Homography Multiply(const Homography& a, const Homography& b) {
  Homography c{};
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) {
      for (int j = 0; j < 3; ++j) c[r * 3 + j] += a[r * 3 + k] * b[k * 3 + j];
    }
  }
  return c;
}

Homography Inverse(const Homography& m) {
  const double det =
      m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
  if (!(std::abs(det) > 1e-12)) throw std::invalid_argument("Inverse: singular homography");
  const double s = 1.0 / det;
  return {s * (m[4] * m[8] - m[5] * m[7]), s * (m[2] * m[7] - m[1] * m[8]), s * (m[1] * m[5] - m[2] * m[4]),
          s * (m[5] * m[6] - m[3] * m[8]), s * (m[0] * m[8] - m[2] * m[6]), s * (m[2] * m[3] - m[0] * m[5]),
          s * (m[3] * m[7] - m[4] * m[6]), s * (m[1] * m[6] - m[0] * m[7]), s * (m[0] * m[4] - m[1] * m[3])};
}

bool ApplyHomography(const Homography& h, double x, double y, double* u, double* v) {
  const double w = h[6] * x + h[7] * y + h[8];
  if (!(std::abs(w) > 1e-12)) return false;
  *u = (h[0] * x + h[1] * y + h[2]) / w;
  *v = (h[3] * x + h[4] * y + h[5]) / w;
  return true;
}

Homography HomographyFromCorners(const std::array<double, 8>& from, const std::array<double, 8>& to) {
  // The 8 x 8 system of the direct linear transform with h33 = 1, solved by Gaussian elimination with pivoting.
  double a[8][9] = {};
  for (int i = 0; i < 4; ++i) {
    const double x = from[2 * i], y = from[2 * i + 1], u = to[2 * i], v = to[2 * i + 1];
    const double row_u[9] = {x, y, 1, 0, 0, 0, -u * x, -u * y, u};
    const double row_v[9] = {0, 0, 0, x, y, 1, -v * x, -v * y, v};
    for (int j = 0; j < 9; ++j) {
      a[2 * i][j] = row_u[j];
      a[2 * i + 1][j] = row_v[j];
    }
  }
  for (int col = 0; col < 8; ++col) {
    int pivot = col;
    for (int r = col + 1; r < 8; ++r) {
      if (std::abs(a[r][col]) > std::abs(a[pivot][col])) pivot = r;
    }
    if (!(std::abs(a[pivot][col]) > 1e-12)) throw std::invalid_argument("HomographyFromCorners: degenerate corners");
    for (int j = 0; j < 9; ++j) std::swap(a[col][j], a[pivot][j]);
    for (int r = 0; r < 8; ++r) {
      if (r == col) continue;
      const double f = a[r][col] / a[col][col];
      for (int j = col; j < 9; ++j) a[r][j] -= f * a[col][j];
    }
  }
  Homography h{};
  for (int i = 0; i < 8; ++i) h[i] = a[i][8] / a[i][i];
  h[8] = 1;
  return h;
}

Homography RandomHomography(std::mt19937* rng, int width, int height, const HomographyOptions& o) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double cx = width / 2.0, cy = height / 2.0;
  const double angle = u(*rng) * o.max_rotation_deg * M_PI / 180.0;
  const double scale = std::exp(u(*rng) * std::log(o.max_scale));
  const Homography to_centre{1, 0, -cx, 0, 1, -cy, 0, 0, 1}, from_centre{1, 0, cx, 0, 1, cy, 0, 0, 1};
  const Homography rot{scale * std::cos(angle),
                       -scale * std::sin(angle),
                       0,
                       scale * std::sin(angle),
                       scale * std::cos(angle),
                       0,
                       0,
                       0,
                       1};
  // Perspective: move the four corners independently, then fit. The corners are rounded to float, as the OpenCV
  // version of this generator did, so seeded evaluation pairs stay the same.
  const double w = width, h = height;
  const std::array<double, 8> corners{0, 0, w, 0, w, h, 0, h};
  std::array<double, 8> moved = corners;
  for (int i = 0; i < 4; ++i) {
    moved[2 * i] = static_cast<float>(moved[2 * i] + static_cast<float>(u(*rng) * o.max_perspective * width));
    moved[2 * i + 1] = static_cast<float>(moved[2 * i + 1] + static_cast<float>(u(*rng) * o.max_perspective * height));
  }
  const Homography persp = HomographyFromCorners(corners, moved);
  // ty before tx: the order in which GCC evaluated the OpenCV version's constructor arguments (seeded pairs).
  const double ty = u(*rng) * o.max_translation * height;
  const double tx = u(*rng) * o.max_translation * width;
  const Homography shift{1, 0, tx, 0, 1, ty, 0, 0, 1};
  Homography H = Multiply(shift, Multiply(from_centre, Multiply(rot, Multiply(to_centre, persp))));
  const double s = 1.0 / H[8];
  for (double& x : H) x *= s;
  return H;
}

HomographyOptions AdaptationHomographyOptions() {
  HomographyOptions mild;
  mild.max_rotation_deg = 15.0;
  mild.max_scale = 1.2;
  mild.max_perspective = 0.08;
  mild.max_translation = 0.05;
  return mild;
}

}  // namespace superncn
