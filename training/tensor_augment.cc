#include "training/tensor_augment.h"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>

#include "matcher/feature_network.h"

namespace superncn {
namespace {

namespace F = torch::nn::functional;

// A CPU generator seeded from the caller's: torch's global generator would tie a batch to whatever ran before.
at::Generator SeededGenerator(std::mt19937* rng) {
  const uint64_t hi = (*rng)(), lo = (*rng)();
  return at::detail::createCPUGenerator((hi << 32) | lo);
}

torch::Tensor Noise(const torch::Tensor& like, double sigma, std::mt19937* rng) {
  return torch::randn(like.sizes(), SeededGenerator(rng), torch::kFloat) * sigma;
}

}  // namespace

torch::Tensor WarpImage(const torch::Tensor& image, const Homography& H, torch::Tensor* valid) {
  CheckShape(image, {-1, -1}, "WarpImage image");
  const int64_t h = image.size(0), w = image.size(1);
  const Homography inv = Inverse(H);
  // Source position of every B pixel: H^-1 (u, v, 1).
  const auto v = torch::arange(h, torch::kDouble).view({h, 1}).expand({h, w});
  const auto u = torch::arange(w, torch::kDouble).view({1, w}).expand({h, w});
  const auto den = inv[6] * u + inv[7] * v + inv[8];
  const auto x = (inv[0] * u + inv[1] * v + inv[2]) / den, y = (inv[3] * u + inv[4] * v + inv[5]) / den;
  if (valid) {  // where the nearest source pixel exists (OpenCV's nearest-neighbour warp of ones)
    *valid = ((x >= -0.5) & (x < w - 0.5) & (y >= -0.5) & (y < h - 0.5) & (den > 0)).to(torch::kFloat);
  }
  // grid_sample's normalised coordinates with align_corners: -1 and 1 are the centres of the first and last pixel.
  const auto grid =
      torch::stack({2.0 * x / std::max<int64_t>(1, w - 1) - 1.0, 2.0 * y / std::max<int64_t>(1, h - 1) - 1.0}, 2)
          .to(torch::kFloat)
          .unsqueeze(0);  // [1, h, w, 2]
  const auto out =
      F::grid_sample(image.to(torch::kFloat).view({1, 1, h, w}), grid,
                     F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kZeros).align_corners(true));
  return out.view({h, w});
}

torch::Tensor GaussianBlurGray(const torch::Tensor& image, double sigma) {
  CheckShape(image, {-1, -1}, "GaussianBlurGray image");
  const int radius = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  const auto t = torch::arange(-radius, radius + 1, torch::kFloat);
  auto k = torch::exp(-(t * t) / (2 * sigma * sigma));
  k = k / k.sum();
  const int64_t h = image.size(0), w = image.size(1);
  auto x = image.to(torch::kFloat).view({1, 1, h, w});
  const int pad_x = std::min<int>(radius, static_cast<int>(w) - 1),
            pad_y = std::min<int>(radius, static_cast<int>(h) - 1);
  x = F::pad(x, F::PadFuncOptions({pad_x, pad_x, pad_y, pad_y}).mode(torch::kReflect));
  x = F::conv2d(x, k.narrow(0, radius - pad_x, 2 * pad_x + 1).view({1, 1, 1, -1}));
  x = F::conv2d(x, k.narrow(0, radius - pad_y, 2 * pad_y + 1).view({1, 1, -1, 1}));
  return x.view({h, w});
}

torch::Tensor PhotometricDistortionGray(const torch::Tensor& image, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto f = image.to(torch::kFloat).clamp_min(0);
  const double gamma = std::exp((u(*rng) - 0.5) * 0.8);
  f = f.pow(gamma);
  const double contrast = 0.7 + 0.6 * u(*rng), brightness = (u(*rng) - 0.5) * 0.3;
  f = (f - 0.5) * contrast + 0.5 + brightness;
  f = f * (0.9 + 0.2 * u(*rng));  // a colour cast, seen in gray
  if (u(*rng) < 0.3) f = GaussianBlurGray(f, 0.5 + 1.0 * u(*rng));
  f = f + Noise(f, 0.02 * u(*rng), rng);
  return f.clamp(0, 1);
}

torch::Tensor SyntheticDomainGray(const torch::Tensor& image, Domain domain, std::mt19937* rng) {
  if (domain == Domain::kDay || domain == Domain::kTwilight) return image;
  CheckShape(image, {-1, -1}, "SyntheticDomainGray image");
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int64_t h = image.size(0), w = image.size(1);
  auto f = image.to(torch::kFloat).clamp(0, 1);
  if (domain == Domain::kNight) {
    f = f.pow(1.8 + 1.2 * u(*rng)) * (0.25 + 0.3 * u(*rng));
    f = f * (0.85 + 0.1 * u(*rng));  // the sodium / blue cast's effect on luminance
    const int glares = 1 + static_cast<int>(4 * u(*rng));
    const auto yy = torch::arange(h, torch::kFloat).view({h, 1}), xx = torch::arange(w, torch::kFloat).view({1, w});
    for (int i = 0; i < glares; ++i) {  // street lights: a blurred bright disc, as a Gaussian of its blurred peak
      const double cx = u(*rng) * w, cy = u(*rng) * h, r = 2 + 6 * u(*rng), sigma = 6 + 10 * u(*rng);
      const double peak = 3.0 * 0.9 * (1.0 - std::exp(-r * r / (2 * sigma * sigma)));
      f = f + peak * torch::exp(-((xx - cx) * (xx - cx) + (yy - cy) * (yy - cy)) / (2 * sigma * sigma));
    }
    f = f + Noise(f, 0.02 + 0.03 * u(*rng), rng);
  } else if (domain == Domain::kFog) {
    f = GaussianBlurGray(f, 1.0 + 2.0 * u(*rng));
    const double density = 0.3 + 0.4 * u(*rng);
    f = f * (1 - density) + density * 0.8;
  } else if (domain == Domain::kSnow) {
    f = f * 0.8 + 0.15;
    auto speckle = (torch::rand({h, w}, SeededGenerator(rng), torch::kFloat) > 0.985).to(torch::kFloat);
    f = f + 1.5 * GaussianBlurGray(speckle, 0.8);
  }
  return f.clamp(0, 1);
}

}  // namespace superncn
