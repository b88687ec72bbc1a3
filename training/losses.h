// Stage-1 and stage-2 losses and the gradient reversal layer.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "util/epipolar.h"
#include "util/homography.h"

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

// The confusion loss of the encoder (Tzeng et al. 2015): cross-entropy of the classifier's output on features
// [B, C, h, w] against the uniform distribution over its classes (minimal, ln K, when it cannot tell them apart).
// The classifier is held fixed: the gradient reaches the features only, never its parameters.
torch::Tensor DomainConfusionLoss(DomainClassifier& classifier, const torch::Tensor& features);

// SuperPoint's detector target: per 8x8 cell the class of its keypoint (0..63, y * 8 + x inside the cell) or 64
// (dustbin). keypoints_xy: [N, 2] flattened pixel coordinates of an H x W image; one keypoint per cell (the first
// one wins).
torch::Tensor DetectorTargets(const std::vector<float>& keypoints_xy, int H, int W);  // [H/8, W/8] int64

// Cross-entropy of [B,65,h,w] logits against [B,h,w] targets, cells weighted by valid [B,h,w] (0/1).
torch::Tensor DetectorLoss(const torch::Tensor& logits, const torch::Tensor& targets, const torch::Tensor& valid);

// SuperPoint's descriptor hinge loss between unit descriptor maps dA [C,h,w] and dB [C,h,w] of cells of
// `cell` pixels: a pair is positive when H maps A's cell centre within `cell` pixels of B's. Positive margin 1,
// negative margin 0.2; mean over all cell pairs whose B cell is valid. Positives are weighted lambda_d; SuperPoint's
// 250 balances ~4 positives among its 1200 cells (lambda_d x positive share ~ 1). With other grids that weight makes
// collapse (every descriptor equal) the easy minimum, so lambda_d <= 0 means "number of cells / 5", the same balance.
torch::Tensor DescriptorHingeLoss(const torch::Tensor& dA, const torch::Tensor& dB, const Homography& H, int cell,
                                  const torch::Tensor& valid_b_cells, double lambda_d = 0.0);

// InfoNCE over cells: each cell of A whose centre H maps inside B (and onto a valid B cell) must pick the B cell that
// contains the mapped centre among all B cells, by softmax(dA . dB / temperature); and the same from B to A under
// H^-1. Unlike the hinge loss it trains exactly what NC and the merge read (which cell wins), has no margins to
// balance and no collapsed minimum. dA, dB: [C, h, w] unit descriptors of cells of `cell` pixels; valid_b_cells [h, w].
torch::Tensor DescriptorNceLoss(const torch::Tensor& dA, const torch::Tensor& dB, const Homography& H, int cell,
                                const torch::Tensor& valid_b_cells, double temperature);

// InfoNCE at keypoints: the maps fA, fB [C, h, w] of an image of W x H pixels are sampled bilinearly ("fixed"
// sampling, as the matcher does) at A's keypoints and at their images under Hab, L2-normalised, and each keypoint must
// pick its own image among all of them (both directions). keypoints_a_xy: [N, 2] flattened. Keypoints that leave B
// or land on invalid B pixels (valid_b [H, W] float, on the CPU) are skipped; fewer than 2 left gives 0. This trains
// the merge descriptor at the pixel, where the cell hinge loss only asks for +-`cell` px.
torch::Tensor KeypointNceLoss(const torch::Tensor& fA, const torch::Tensor& fB,
                              const std::vector<float>& keypoints_a_xy, const Homography& Hab,
                              const torch::Tensor& valid_b, double temperature);

// Supervision from relative pose alone (real viewpoint change, where no homography holds): InfoNCE whose positive
// set is the epipolar line, the contrastive form of CAPS's epipolar loss (Wang et al. 2020). Each query of A
// (unit descriptors queries_a [N, C] at query_xy_a [N, 2] flattened, pixel centres at integers) scores every cell of
// B's unit grid dB [C, h, w] (cells of `cell` pixels, centres at cell (j + 0.5) - 0.5) by softmax(q . d / temperature)
// and must put its mass on the cells whose centre lies within band px of its epipolar line F x_a; the loss is
// -log of that mass, averaged over the queries whose line meets B's grid (0 when none does). The true match is one
// of those cells, so the minimum asks for descriptors that tell the line's cells from the rest, never for a single
// winner the pose cannot name.
torch::Tensor EpipolarNceLoss(const torch::Tensor& queries_a, const std::vector<float>& query_xy_a,
                              const torch::Tensor& dB, int cell, const FundamentalMatrix& F, double band,
                              double temperature);

// EpipolarNceLoss over cells in both directions: every cell of dA [C, h, w] against dB's grid under F, and every
// cell of dB against dA's under F^T; the mean of the two.
torch::Tensor CellEpipolarNceLoss(const torch::Tensor& dA, const torch::Tensor& dB, int cell,
                                  const FundamentalMatrix& F, double temperature);

// The 1/8 merge descriptor's epipolar loss: A's keypoints, sampled from fA [C, h, w] as the matcher samples them,
// against B's 1/8 grid (unit-normalised fB, band 0.75 cells), and B's keypoints against A's grid under F^T; the mean
// of the two. Images of W x H pixels; keypoints [N, 2] flattened.
torch::Tensor KeypointEpipolarNceLoss(const torch::Tensor& fA, const torch::Tensor& fB,
                                      const std::vector<float>& keypoints_a_xy,
                                      const std::vector<float>& keypoints_b_xy, const FundamentalMatrix& F, int W,
                                      int H, double temperature);

}  // namespace superncn
