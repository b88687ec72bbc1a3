#include "examples/synthetic_conditions.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace superncn {
namespace {

// Noise drawn from the caller's generator: cv::randn / cv::randu use OpenCV's global RNG, which cv::findHomography's
// RANSAC also advances, so seeded pairs would depend on what ran before them.
cv::RNG SeededNoise(std::mt19937* rng) {
  const uint64_t hi = (*rng)(), lo = (*rng)();
  return cv::RNG((hi << 32) | lo);
}

}  // namespace

void PhotometricDistortion(cv::Mat* bgr, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  cv::Mat f;
  bgr->convertTo(f, CV_32FC3, 1.0 / 255.0);
  const double gamma = std::exp((u(*rng) - 0.5) * 0.8);
  cv::pow(cv::max(f, 0.0), gamma, f);
  const double contrast = 0.7 + 0.6 * u(*rng), brightness = (u(*rng) - 0.5) * 0.3;
  f = (f - 0.5) * contrast + 0.5 + brightness;
  const cv::Scalar cast(0.9 + 0.2 * u(*rng), 0.9 + 0.2 * u(*rng), 0.9 + 0.2 * u(*rng));
  cv::multiply(f, cast, f);
  if (u(*rng) < 0.3) cv::GaussianBlur(f, f, cv::Size(0, 0), 0.5 + 1.0 * u(*rng));
  cv::Mat noise(f.size(), f.type());
  SeededNoise(rng).fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(0.02 * u(*rng)));
  f += noise;
  f.convertTo(*bgr, CV_8UC3, 255.0);
}

void ApplySyntheticDomain(cv::Mat* bgr, Domain domain, std::mt19937* rng) {
  if (domain == Domain::kDay || domain == Domain::kTwilight) return;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  cv::Mat f;
  bgr->convertTo(f, CV_32FC3, 1.0 / 255.0);
  if (domain == Domain::kNight) {
    cv::pow(f, 1.8 + 1.2 * u(*rng), f);
    f *= 0.25 + 0.3 * u(*rng);
    cv::multiply(f, cv::Scalar(1.1 + 0.3 * u(*rng), 0.9, 0.7 + 0.3 * u(*rng)), f);  // sodium / blue cast
    const int glares = 1 + static_cast<int>(4 * u(*rng));
    for (int i = 0; i < glares; ++i) {  // street lights: bright blobs with halos
      const cv::Point c(static_cast<int>(u(*rng) * f.cols), static_cast<int>(u(*rng) * f.rows));
      cv::Mat glare(f.size(), f.type(), cv::Scalar::all(0));
      cv::circle(glare, c, 2 + static_cast<int>(6 * u(*rng)), cv::Scalar(0.8, 0.9, 1.0), cv::FILLED);
      cv::GaussianBlur(glare, glare, cv::Size(0, 0), 6 + 10 * u(*rng));
      f += glare * 3.0;
    }
    cv::Mat noise(f.size(), f.type());
    SeededNoise(rng).fill(noise, cv::RNG::NORMAL, cv::Scalar::all(0), cv::Scalar::all(0.02 + 0.03 * u(*rng)));
    f += noise;
  } else if (domain == Domain::kFog) {
    cv::GaussianBlur(f, f, cv::Size(0, 0), 1.0 + 2.0 * u(*rng));
    const double density = 0.3 + 0.4 * u(*rng);
    f = f * (1 - density) + density * 0.8;
  } else if (domain == Domain::kSnow) {
    f = f * 0.8 + 0.15;
    cv::Mat speckle(f.rows, f.cols, CV_32F);
    SeededNoise(rng).fill(speckle, cv::RNG::UNIFORM, 0, 1);
    cv::threshold(speckle, speckle, 0.985, 1.0, cv::THRESH_BINARY);
    cv::GaussianBlur(speckle, speckle, cv::Size(0, 0), 0.8);
    cv::Mat speckle3;
    cv::merge(std::vector<cv::Mat>{speckle, speckle, speckle}, speckle3);
    f += speckle3 * 1.5;
  }
  f.convertTo(*bgr, CV_8UC3, 255.0);
}

}  // namespace superncn
