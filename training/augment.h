// Random homographies and photometric / synthetic-domain distortions, shared by the trainer and the evaluation
// (bench/ uses RandomHomography with its own seed, so training and evaluation draw from one generator).
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <string>

namespace superncn {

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

// A random homography mapping image A (width x height) to image B of the same size: rotation, scale, perspective
// and translation about the image centre.
cv::Matx33d RandomHomography(std::mt19937* rng, int width, int height, const HomographyOptions& options);

// The domains the domain classifier predicts: real ones from capture times and synthetic ones applied to photos.
enum class Domain : int { kDay = 0, kTwilight = 1, kNight = 2, kFog = 3, kSnow = 4 };
constexpr int kNumDomains = 5;
std::string DomainName(Domain d);

// Domain of a webcam image from its file name (YYYYMMDD_HHMMSS or YYYY_MMDD_HHMM0): by hour of day.
// Returns false when the name carries no time.
bool DomainFromCaptureTime(const std::string& file_name, Domain* domain);

// Brightness, contrast, gamma, noise, blur and colour cast on an 8-bit BGR image.
void PhotometricDistortion(cv::Mat* bgr, std::mt19937* rng);
// A synthetic condition applied to an 8-bit BGR image: night (strong gamma darkening, noise, colour cast, glare),
// fog (blur, contrast loss towards grey-white), snow (bright speckle, lower contrast). kDay leaves it unchanged.
void ApplySyntheticDomain(cv::Mat* bgr, Domain domain, std::mt19937* rng);

}  // namespace superncn
