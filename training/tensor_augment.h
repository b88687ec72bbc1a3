// The data pipeline's warps and distortions on grayscale tensors, for the libtorch-only trainer (GPU machines have
// no C++ OpenCV). They follow augment.h's OpenCV versions on one channel: a colour cast becomes a gain. Every random
// number comes from the caller's generator, so a seeded batch is reproducible.
#pragma once

#include <torch/torch.h>

#include <random>

#include "util/domain.h"
#include "util/homography.h"

namespace superncn {

// B = A warped by H (A pixel -> B pixel, centres at integers): B(p) = A(H^-1 p), bilinear, 0 outside.
// image: [H, W] float; returns [H, W]; *valid (optional) gets [H, W] float 1 where B has A's content.
torch::Tensor WarpImage(const torch::Tensor& image, const Homography& H, torch::Tensor* valid);

// Brightness, contrast, gamma, gain, blur and noise on a [H, W] float image in [0, 1] (clamped to [0, 1]).
torch::Tensor PhotometricDistortionGray(const torch::Tensor& image, std::mt19937* rng);
// Synthetic night (gamma darkening, gain, glare, noise), fog (blur, contrast loss towards grey-white) or snow
// (lift, bright speckle) on a [H, W] float image in [0, 1]; kDay and kTwilight leave it unchanged.
torch::Tensor SyntheticDomainGray(const torch::Tensor& image, Domain domain, std::mt19937* rng);

// Gaussian blur of a [H, W] float image (reflected borders).
torch::Tensor GaussianBlurGray(const torch::Tensor& image, double sigma);

}  // namespace superncn
