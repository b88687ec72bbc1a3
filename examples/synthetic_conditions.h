// Synthetic conditions and photometric distortions on 8-bit BGR photos (OpenCV), shared by the trainer and the
// evaluation, so both draw from one generator (bench/ with its own seed).
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <string>

#include "util/domain.h"
#include "util/homography.h"

namespace superncn {

// The OpenCV form of a plain homography.
inline cv::Matx33d ToMatx(const Homography& h) { return cv::Matx33d(h.data()); }

// Brightness, contrast, gamma, noise, blur and colour cast on an 8-bit BGR image.
void PhotometricDistortion(cv::Mat* bgr, std::mt19937* rng);
// A synthetic condition applied to an 8-bit BGR image: night (strong gamma darkening, noise, colour cast, glare),
// fog (blur, contrast loss towards grey-white), snow (bright speckle, lower contrast). kDay leaves it unchanged.
void ApplySyntheticDomain(cv::Mat* bgr, Domain domain, std::mt19937* rng);

}  // namespace superncn
