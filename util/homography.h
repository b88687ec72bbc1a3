// Plain 3x3 homographies and the project's one random-warp generator: the training pairs, the evaluation's
// ground-truth warps and the warps of homographic adaptation (inference and the training teacher) all draw from it.
// No OpenCV, no libtorch, so the libtorch-only trainer (GPU machines have no C++ OpenCV) has it too.
#pragma once

#include <array>
#include <random>

namespace superncn {

// Row-major 3x3 matrix mapping image A pixel centres to image B pixel centres (centres at integers).
using Homography = std::array<double, 9>;

struct HomographyOptions {
  // Max rotation in degrees.
  double max_rotation_deg = 25.0;
  // Scale drawn log-uniformly in [1 / max_scale, max_scale].
  double max_scale = 1.3;
  // Max perspective corner displacement as a fraction of the image size.
  double max_perspective = 0.12;
  // Max translation as a fraction of the image size (kept so the warped image stays mostly inside).
  double max_translation = 0.08;
};

Homography IdentityHomography();
Homography Multiply(const Homography& a, const Homography& b);  // a * b
// Throws std::invalid_argument for a singular matrix.
Homography Inverse(const Homography& h);
// Maps (x, y); returns false where the point goes to infinity (w ~ 0).
bool ApplyHomography(const Homography& h, double x, double y, double* u, double* v);
// The homography taking the four `from` corners to the four `to` corners (x0, y0, ..., x3, y3), normalised h33 = 1.
Homography HomographyFromCorners(const std::array<double, 8>& from, const std::array<double, 8>& to);

// A random homography mapping image A (width x height) to image B of the same size: rotation, scale, perspective
// and translation about the image centre.
Homography RandomHomography(std::mt19937* rng, int width, int height, const HomographyOptions& options);

// The mild warps of homographic adaptation: rotation 15 degrees, scale 1.2, perspective 0.08, translation 0.05.
HomographyOptions AdaptationHomographyOptions();

}  // namespace superncn
