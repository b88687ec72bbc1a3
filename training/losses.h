// Stage-1 and stage-2 losses and the gradient reversal layer.
#pragma once

#include <torch/torch.h>

#include <opencv2/core.hpp>
#include <vector>

namespace superncn {

// Forward: identity. Backward: gradient x (-lambda). (Ganin & Lempitsky 2015.)
torch::Tensor GradientReversal(const torch::Tensor& x, double lambda);

// The domain classifier behind the reversal layer: per-cell L2 normalisation, conv 3x3 256->64 + ReLU, global
// average pool, linear 64->classes.
class DomainClassifierImpl : public torch::nn::Module {
 public:
  DomainClassifierImpl(int in_channels, int num_domains);
  torch::Tensor forward(const torch::Tensor& features);  // [B, C, h, w] -> logits [B, num_domains]

 private:
  torch::nn::Conv2d conv{nullptr};
  torch::nn::Linear linear{nullptr};
};
TORCH_MODULE(DomainClassifier);

// SuperPoint's detector target: per 8x8 cell the class of its keypoint (0..63, y * 8 + x inside the cell) or 64
// (dustbin). keypoints in pixel coordinates of an H x W image; one keypoint per cell (the first one wins).
torch::Tensor DetectorTargets(const std::vector<cv::Point2f>& keypoints, int H, int W);  // [H/8, W/8] int64

// Cross-entropy of [B,65,h,w] logits against [B,h,w] targets, cells weighted by valid [B,h,w] (0/1).
torch::Tensor DetectorLoss(const torch::Tensor& logits, const torch::Tensor& targets, const torch::Tensor& valid);

// SuperPoint's descriptor hinge loss between unit descriptor maps dA [C,h,w] and dB [C,h,w] of cells of
// `cell` pixels: a pair is positive when H maps A's cell centre within `cell` pixels of B's. Positive margin 1,
// negative margin 0.2; mean over all cell pairs whose B cell is valid. Positives are weighted lambda_d; SuperPoint's
// 250 balances ~4 positives among its 1200 cells (lambda_d x positive share ~ 1). With other grids that weight makes
// collapse (every descriptor equal) the easy minimum, so lambda_d <= 0 means "number of cells / 5", the same balance.
torch::Tensor DescriptorHingeLoss(const torch::Tensor& dA, const torch::Tensor& dB, const cv::Matx33d& H, int cell,
                                  const torch::Tensor& valid_b_cells, double lambda_d = 0.0);

}  // namespace superncn
