#include "training/losses.h"

#include "matcher/feature_network.h"

namespace superncn {
namespace {

struct GradReverse : public torch::autograd::Function<GradReverse> {
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& x, double lambda) {
    ctx->saved_data["lambda"] = lambda;
    return x.clone();
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const double lambda = ctx->saved_data["lambda"].toDouble();
    return {grads[0] * -lambda, torch::Tensor()};
  }
};

}  // namespace

torch::Tensor GradientReversal(const torch::Tensor& x, double lambda) { return GradReverse::apply(x, lambda); }

DomainClassifierImpl::DomainClassifierImpl(int in_channels, int num_domains) {
  conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_channels, 64, 3).padding(1)));
  linear = register_module("linear", torch::nn::Linear(64, num_domains));
}

torch::Tensor DomainClassifierImpl::forward(const torch::Tensor& features) {
  // Unit-normalised cells: the encoder cannot "win" the adversarial game by inflating its features (unbounded
  // ReLU features made the reversed loss diverge); it has to change what they say.
  const auto unit = torch::nn::functional::normalize(features, torch::nn::functional::NormalizeFuncOptions().dim(1));
  return linear(torch::relu(conv(unit)).mean({2, 3}));
}

torch::Tensor DetectorTargets(const std::vector<cv::Point2f>& keypoints, int H, int W) {
  torch::Tensor t = torch::full({H / 8, W / 8}, 64, torch::kLong);
  auto a = t.accessor<int64_t, 2>();
  for (const auto& p : keypoints) {
    const int x = static_cast<int>(std::lround(p.x)), y = static_cast<int>(std::lround(p.y));
    if (x < 0 || y < 0 || x >= W || y >= H) continue;
    if (a[y / 8][x / 8] != 64) continue;
    a[y / 8][x / 8] = (y % 8) * 8 + (x % 8);
  }
  return t;
}

torch::Tensor DetectorLoss(const torch::Tensor& logits, const torch::Tensor& targets, const torch::Tensor& valid) {
  CheckShape(logits, {-1, 65, -1, -1}, "DetectorLoss logits");
  const auto ce = torch::nn::functional::cross_entropy(
      logits, targets, torch::nn::functional::CrossEntropyFuncOptions().reduction(torch::kNone));  // [B,h,w]
  return (ce * valid).sum() / valid.sum().clamp_min(1.0);
}

torch::Tensor DescriptorHingeLoss(const torch::Tensor& dA, const torch::Tensor& dB, const cv::Matx33d& H, int cell,
                                  const torch::Tensor& valid_b_cells, double lambda_d) {
  const int64_t C = dA.size(0), h = dA.size(1), w = dA.size(2);
  // Cell centres (pixel centres at integers: cell c covers pixels c*cell .. c*cell+cell-1).
  torch::Tensor warped = torch::empty({h * w, 2});
  torch::Tensor centres = torch::empty({h * w, 2});
  auto wa = warped.accessor<float, 2>();
  auto ca = centres.accessor<float, 2>();
  for (int64_t r = 0; r < h; ++r) {
    for (int64_t c = 0; c < w; ++c) {
      const double x = c * cell + (cell - 1) / 2.0, y = r * cell + (cell - 1) / 2.0;
      const cv::Vec3d q = H * cv::Vec3d(x, y, 1);
      wa[r * w + c][0] = static_cast<float>(q[0] / q[2]);
      wa[r * w + c][1] = static_cast<float>(q[1] / q[2]);
      ca[r * w + c][0] = static_cast<float>(x);
      ca[r * w + c][1] = static_cast<float>(y);
    }
  }
  const auto dist = torch::cdist(warped, centres);                       // [nA, nB]
  const auto positive = (dist <= static_cast<double>(cell)).to(torch::kFloat).to(dA.device());
  const auto dot = torch::mm(dA.reshape({C, h * w}).t(), dB.reshape({C, h * w}));  // [nA, nB]
  if (lambda_d <= 0) lambda_d = h * w / 5.0;
  const auto loss = lambda_d * positive * torch::relu(1.0 - dot) + (1.0 - positive) * torch::relu(dot - 0.2);
  const auto valid = valid_b_cells.reshape({1, h * w});
  return (loss * valid).sum() / (valid.sum() * h * w).clamp_min(1.0);
}

}  // namespace superncn
