#include "training/losses.h"

#include <cmath>
#include <limits>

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

torch::Tensor DomainConfusionLoss(DomainClassifier& classifier, const torch::Tensor& features) {
  std::vector<bool> had_grad;
  for (auto& p : classifier->parameters()) {
    had_grad.push_back(p.requires_grad());
    p.requires_grad_(false);
  }
  const torch::Tensor loss = -torch::log_softmax(classifier->forward(features), 1).mean();
  size_t i = 0;
  for (auto& p : classifier->parameters()) p.requires_grad_(had_grad[i++]);
  return loss;
}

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

torch::Tensor DetectorTargets(const std::vector<float>& keypoints_xy, int H, int W) {
  torch::Tensor t = torch::full({H / 8, W / 8}, 64, torch::kLong);
  auto a = t.accessor<int64_t, 2>();
  for (size_t i = 0; i + 1 < keypoints_xy.size(); i += 2) {
    const int x = static_cast<int>(std::lround(keypoints_xy[i])),
              y = static_cast<int>(std::lround(keypoints_xy[i + 1]));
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

namespace {

// Cell-centre coordinates of an h x w grid of `cell`-pixel cells and their images under H: [h w, 2] each.
void CellCentres(int64_t h, int64_t w, int cell, const Homography& H, torch::Tensor* centres, torch::Tensor* warped) {
  *centres = torch::empty({h * w, 2});
  *warped = torch::empty({h * w, 2});
  auto ca = centres->accessor<float, 2>();
  auto wa = warped->accessor<float, 2>();
  for (int64_t r = 0; r < h; ++r) {
    for (int64_t c = 0; c < w; ++c) {
      const double x = c * cell + (cell - 1) / 2.0, y = r * cell + (cell - 1) / 2.0;
      double u = -1e9, v = -1e9;  // a centre sent to infinity matches nothing
      ApplyHomography(H, x, y, &u, &v);
      ca[r * w + c][0] = static_cast<float>(x);
      ca[r * w + c][1] = static_cast<float>(y);
      wa[r * w + c][0] = static_cast<float>(u);
      wa[r * w + c][1] = static_cast<float>(v);
    }
  }
}

// One direction of DescriptorNceLoss: valid cells of `from` pick among the cells of `to`; their targets (the cell
// that contains the mapped centre) must lie inside `to` and be valid there.
torch::Tensor CellNceDirection(const torch::Tensor& from, const torch::Tensor& to, const Homography& H, int cell,
                               const torch::Tensor& valid_from, const torch::Tensor& valid_to, double temperature) {
  const int64_t C = from.size(0), h = from.size(1), w = from.size(2);
  torch::Tensor centres, warped;
  CellCentres(h, w, cell, H, &centres, &warped);
  const auto col = torch::floor(warped.select(1, 0) / cell).to(torch::kLong);
  const auto row = torch::floor(warped.select(1, 1) / cell).to(torch::kLong);
  auto inside = (col >= 0) & (col < w) & (row >= 0) & (row < h);
  const auto target = (row.clamp(0, h - 1) * w + col.clamp(0, w - 1));
  inside = inside & (valid_to.reshape({h * w}).cpu().index_select(0, target) > 0.5) &
           (valid_from.reshape({h * w}).cpu() > 0.5);
  const auto rows = inside.nonzero().squeeze(1);
  if (rows.numel() == 0) return torch::zeros({}, from.options());
  const auto device = from.device();
  const auto logits = torch::mm(from.reshape({C, h * w}).t().index_select(0, rows.to(device)), to.reshape({C, h * w})) /
                      temperature;  // [n, h w]
  return torch::nn::functional::cross_entropy(logits, target.index_select(0, rows).to(device));
}

}  // namespace

torch::Tensor DescriptorHingeLoss(const torch::Tensor& dA, const torch::Tensor& dB, const Homography& H, int cell,
                                  const torch::Tensor& valid_b_cells, double lambda_d) {
  const int64_t C = dA.size(0), h = dA.size(1), w = dA.size(2);
  torch::Tensor centres, warped;  // pixel centres at integers: cell c covers pixels c*cell .. c*cell+cell-1
  CellCentres(h, w, cell, H, &centres, &warped);
  const auto dist = torch::cdist(warped, centres);  // [nA, nB]
  const auto positive = (dist <= static_cast<double>(cell)).to(torch::kFloat).to(dA.device());
  const auto dot = torch::mm(dA.reshape({C, h * w}).t(), dB.reshape({C, h * w}));  // [nA, nB]
  if (lambda_d <= 0) lambda_d = h * w / 5.0;
  const auto loss = lambda_d * positive * torch::relu(1.0 - dot) + (1.0 - positive) * torch::relu(dot - 0.2);
  const auto valid = valid_b_cells.reshape({1, h * w});
  return (loss * valid).sum() / (valid.sum() * h * w).clamp_min(1.0);
}

torch::Tensor DescriptorNceLoss(const torch::Tensor& dA, const torch::Tensor& dB, const Homography& H, int cell,
                                const torch::Tensor& valid_b_cells, double temperature) {
  CheckShape(dA, {-1, -1, -1}, "DescriptorNceLoss dA");
  CheckShape(dB, {dA.size(0), dA.size(1), dA.size(2)}, "DescriptorNceLoss dB");
  CheckShape(valid_b_cells, {dA.size(1), dA.size(2)}, "DescriptorNceLoss valid_b_cells");
  if (!(temperature > 0)) throw std::invalid_argument("DescriptorNceLoss: temperature must be > 0");
  const torch::Tensor valid_a = torch::ones_like(valid_b_cells);  // A is the unwarped image
  return 0.5 * (CellNceDirection(dA, dB, H, cell, valid_a, valid_b_cells, temperature) +
                CellNceDirection(dB, dA, Inverse(H), cell, valid_b_cells, valid_a, temperature));
}

torch::Tensor KeypointNceLoss(const torch::Tensor& fA, const torch::Tensor& fB,
                              const std::vector<float>& keypoints_a_xy, const Homography& Hab,
                              const torch::Tensor& valid_b, double temperature) {
  CheckShape(fA, {-1, -1, -1}, "KeypointNceLoss fA");
  CheckShape(fB, {fA.size(0), fA.size(1), fA.size(2)}, "KeypointNceLoss fB");
  CheckShape(valid_b, {-1, -1}, "KeypointNceLoss valid_b");
  if (!(temperature > 0)) throw std::invalid_argument("KeypointNceLoss: temperature must be > 0");
  const int W = static_cast<int>(valid_b.size(1)), H = static_cast<int>(valid_b.size(0));
  const torch::Tensor valid = valid_b.to(torch::kCPU, torch::kFloat).contiguous();
  const auto va = valid.accessor<float, 2>();
  std::vector<float> xy_a, xy_b;
  for (size_t i = 0; i + 1 < keypoints_a_xy.size(); i += 2) {
    const float px = keypoints_a_xy[i], py = keypoints_a_xy[i + 1];
    double x = -1, y = -1;
    if (!ApplyHomography(Hab, px, py, &x, &y)) continue;
    if (!(x >= 0 && y >= 0 && x <= W - 1 && y <= H - 1)) continue;
    if (va[std::lround(y)][std::lround(x)] < 0.5f) continue;
    xy_a.insert(xy_a.end(), {px, py});
    xy_b.insert(xy_b.end(), {static_cast<float>(x), static_cast<float>(y)});
  }
  const int64_t n = static_cast<int64_t>(xy_a.size() / 2);
  if (n < 2) return torch::zeros({}, fA.options());
  namespace F = torch::nn::functional;
  // Sampled exactly as the matcher samples its merge descriptors.
  const auto da = SampleUnitDescriptors(fA.unsqueeze(0), xy_a, W, H),
             db = SampleUnitDescriptors(fB.unsqueeze(0), xy_b, W, H);
  const auto logits = torch::mm(da, db.t()) / temperature;  // [n, n]
  const auto target = torch::arange(n, torch::TensorOptions().dtype(torch::kLong).device(fA.device()));
  return 0.5 * (F::cross_entropy(logits, target) + F::cross_entropy(logits.t(), target));
}

torch::Tensor EpipolarNceLoss(const torch::Tensor& queries_a, const std::vector<float>& query_xy_a,
                              const torch::Tensor& dB, int cell, const FundamentalMatrix& F, double band,
                              double temperature) {
  CheckShape(queries_a, {-1, -1}, "EpipolarNceLoss queries_a");
  CheckShape(dB, {queries_a.size(1), -1, -1}, "EpipolarNceLoss dB");
  const int64_t n = queries_a.size(0);
  if (static_cast<int64_t>(query_xy_a.size()) != 2 * n) {
    throw std::invalid_argument("EpipolarNceLoss: query_xy_a holds " + std::to_string(query_xy_a.size()) +
                                " numbers for " + std::to_string(n) + " queries");
  }
  if (!(temperature > 0)) throw std::invalid_argument("EpipolarNceLoss: temperature must be > 0");
  if (!(band > 0) || cell < 1) throw std::invalid_argument("EpipolarNceLoss: band and cell must be > 0");
  const int64_t C = dB.size(0), h = dB.size(1), w = dB.size(2);
  // Lines of the queries in B (a x + b y + c = 0, normalised so that a^2 + b^2 = 1): [n, 3].
  auto lines = torch::empty({n, 3}, torch::kDouble);
  auto l = lines.accessor<double, 2>();
  for (int64_t i = 0; i < n; ++i) {
    const double x = query_xy_a[2 * i], y = query_xy_a[2 * i + 1];
    const double a = F[0] * x + F[1] * y + F[2], b = F[3] * x + F[4] * y + F[5], c = F[6] * x + F[7] * y + F[8];
    const double norm = std::max(std::hypot(a, b), 1e-300);
    l[i][0] = a / norm;
    l[i][1] = b / norm;
    l[i][2] = c / norm;
  }
  torch::Tensor centres, unused;
  CellCentres(h, w, cell, IdentityHomography(), &centres, &unused);  // [h w, 2]
  const auto homogeneous = torch::cat({centres.to(torch::kDouble), torch::ones({h * w, 1}, torch::kDouble)}, 1);
  const auto positive = (torch::mm(lines, homogeneous.t()).abs() <= band);  // [n, h w]
  const auto rows = positive.any(1).nonzero().squeeze(1);
  if (rows.numel() == 0) return torch::zeros({}, queries_a.options());
  const auto device = queries_a.device();
  const auto logits = torch::mm(queries_a.index_select(0, rows.to(device)), dB.reshape({C, h * w})) / temperature;
  const auto mask = positive.index_select(0, rows).to(device);
  const auto on_line = logits.masked_fill(mask.logical_not(), -std::numeric_limits<float>::infinity());
  return (torch::logsumexp(logits, 1) - torch::logsumexp(on_line, 1)).mean();
}

torch::Tensor CellEpipolarNceLoss(const torch::Tensor& dA, const torch::Tensor& dB, int cell,
                                  const FundamentalMatrix& F, double temperature) {
  CheckShape(dA, {-1, -1, -1}, "CellEpipolarNceLoss dA");
  CheckShape(dB, {dA.size(0), -1, -1}, "CellEpipolarNceLoss dB");
  auto direction = [&](const torch::Tensor& from, const torch::Tensor& to, const FundamentalMatrix& f) {
    const int64_t C = from.size(0), h = from.size(1), w = from.size(2);
    torch::Tensor centres, unused;
    CellCentres(h, w, cell, IdentityHomography(), &centres, &unused);
    const std::vector<float> xy(centres.data_ptr<float>(), centres.data_ptr<float>() + centres.numel());
    return EpipolarNceLoss(from.reshape({C, h * w}).t(), xy, to, cell, f, 0.75 * cell, temperature);
  };
  return 0.5 * (direction(dA, dB, F) + direction(dB, dA, SwapViews(F)));
}

torch::Tensor KeypointEpipolarNceLoss(const torch::Tensor& fA, const torch::Tensor& fB,
                                      const std::vector<float>& keypoints_a_xy,
                                      const std::vector<float>& keypoints_b_xy, const FundamentalMatrix& F, int W,
                                      int H, double temperature) {
  CheckShape(fA, {-1, -1, -1}, "KeypointEpipolarNceLoss fA");
  CheckShape(fB, {fA.size(0), fA.size(1), fA.size(2)}, "KeypointEpipolarNceLoss fB");
  const int cell = W / static_cast<int>(fA.size(2));
  namespace Fn = torch::nn::functional;
  auto direction = [&](const torch::Tensor& from, const torch::Tensor& to, const std::vector<float>& xy,
                       const FundamentalMatrix& f) {
    if (xy.size() < 2) return torch::zeros({}, fA.options());
    const auto queries = SampleUnitDescriptors(from.unsqueeze(0), xy, W, H);
    const auto grid = Fn::normalize(to.unsqueeze(0), Fn::NormalizeFuncOptions().dim(1)).squeeze(0);
    return EpipolarNceLoss(queries, xy, grid, cell, f, 0.75 * cell, temperature);
  };
  return 0.5 * (direction(fA, fB, keypoints_a_xy, F) + direction(fB, fA, keypoints_b_xy, SwapViews(F)));
}

}  // namespace superncn
