#include "matcher/neighbourhood_consensus.h"

#include <stdexcept>

#include "matcher/feature_network.h"

namespace superncn {
namespace {

// Swaps the A and B axes of [B,C,hA,wA,hB,wB].
torch::Tensor SwapImages(const torch::Tensor& x) { return x.permute({0, 1, 4, 5, 2, 3}); }

}  // namespace

void NeighbourhoodConsensusOptions::Check() const {
  if (kernel_sizes.empty() || kernel_sizes.size() != channels.size()) {
    throw std::invalid_argument(
        "NeighbourhoodConsensusOptions: kernel_sizes and channels need the same, non-zero length");
  }
  for (int k : kernel_sizes) {
    if (k < 1 || k % 2 == 0) throw std::invalid_argument("NeighbourhoodConsensusOptions::kernel_sizes must be odd");
  }
  for (int c : channels) {
    if (c < 1) throw std::invalid_argument("NeighbourhoodConsensusOptions::channels must be >= 1");
  }
  if (channels.back() != 1)
    throw std::invalid_argument("NeighbourhoodConsensusOptions: the last layer needs 1 channel");
}

torch::Tensor FeatureCorrelation(const torch::Tensor& fA, const torch::Tensor& fB) {
  CheckShape(fA, {-1, -1, -1, -1}, "FeatureCorrelation fA");
  CheckShape(fB, {fA.size(0), fA.size(1), -1, -1}, "FeatureCorrelation fB");
  const int64_t B = fA.size(0), C = fA.size(1), hA = fA.size(2), wA = fA.size(3), hB = fB.size(2), wB = fB.size(3);
  const auto a = fA.reshape({B, C, hA * wA}).transpose(1, 2);  // [B, hA*wA, C]
  const auto b = fB.reshape({B, C, hB * wB});                  // [B, C, hB*wB]
  return torch::bmm(a, b).view({B, 1, hA, wA, hB, wB});
}

torch::Tensor MutualMatching(const torch::Tensor& corr) {
  CheckShape(corr, {-1, 1, -1, -1, -1, -1}, "MutualMatching input");
  const int64_t B = corr.size(0), hA = corr.size(2), wA = corr.size(3), hB = corr.size(4), wB = corr.size(5);
  const auto flat = corr.view({B, hA * wA, hB * wB});
  const auto max_over_a = std::get<0>(flat.max(1, true));  // [B, 1, nB]: best A for each B cell
  const auto max_over_b = std::get<0>(flat.max(2, true));  // [B, nA, 1]
  const auto filtered = flat * (flat / (max_over_a + 1e-5)) * (flat / (max_over_b + 1e-5));
  return filtered.view_as(corr);
}

NeighbourhoodConsensusImpl::NeighbourhoodConsensusImpl(const NeighbourhoodConsensusOptions& options)
    : options_(options) {
  options.Check();
  int in = 1;
  for (size_t i = 0; i < options.kernel_sizes.size(); ++i) {
    layers_.push_back(
        register_module("conv" + std::to_string(i), Conv4d(in, options.channels[i], options.kernel_sizes[i])));
    // A small positive bias keeps the ReLU stack alive at initialisation, so the weakly supervised loss has a
    // gradient from the first step (with PyTorch's default init the last ReLU can be dead everywhere).
    torch::NoGradGuard no_grad;
    layers_.back()->bias.fill_(0.1);
    in = options.channels[i];
  }
}

torch::Tensor NeighbourhoodConsensusImpl::Stack(torch::Tensor x) {
  for (auto& layer : layers_) x = torch::relu(layer(x));
  return x;
}

torch::Tensor NeighbourhoodConsensusImpl::forward(const torch::Tensor& corr) {
  CheckShape(corr, {-1, 1, -1, -1, -1, -1}, "NeighbourhoodConsensus input");
  if (!options_.symmetric) return Stack(corr);
  return Stack(corr) + SwapImages(Stack(SwapImages(corr).contiguous()));
}

torch::Tensor ConsensusCorrelation(NeighbourhoodConsensus& nc, const torch::Tensor& dA, const torch::Tensor& dB) {
  auto corr = MutualMatching(FeatureCorrelation(dA, dB));
  corr = nc->forward(corr);
  return MutualMatching(corr);
}

torch::Tensor MatchScore(const torch::Tensor& corr) {
  CheckShape(corr, {-1, 1, -1, -1, -1, -1}, "MatchScore input");
  const int64_t B = corr.size(0), nA = corr.size(2) * corr.size(3), nB = corr.size(4) * corr.size(5);
  const auto flat = corr.reshape({B, nA, nB});
  const auto score_a = std::get<0>(torch::softmax(flat, 1).max(1)).mean(1);  // per B cell: best A
  const auto score_b = std::get<0>(torch::softmax(flat, 2).max(2)).mean(1);  // per A cell: best B
  return 0.5 * (score_a + score_b);
}

std::vector<CellMatch> MutualCellMatches(const torch::Tensor& corr, float min_score) {
  CheckShape(corr, {1, 1, -1, -1, -1, -1}, "MutualCellMatches input");
  const int64_t hA = corr.size(2), wA = corr.size(3), hB = corr.size(4), wB = corr.size(5);
  const auto flat = corr.reshape({hA * wA, hB * wB}).to(torch::kCPU, torch::kFloat);
  const auto soft_b = torch::softmax(flat, 1);
  const auto [score_b, best_b] = soft_b.max(1);  // [nA]
  const auto best_a = std::get<1>(flat.max(0));  // [nB]
  auto sb = score_b.accessor<float, 1>();
  auto bb = best_b.accessor<int64_t, 1>();
  auto ba = best_a.accessor<int64_t, 1>();
  std::vector<CellMatch> matches;
  for (int64_t a = 0; a < hA * wA; ++a) {
    const int64_t b = bb[a];
    if (ba[b] != a || sb[a] < min_score) continue;
    matches.push_back({static_cast<int>(a / wA), static_cast<int>(a % wA), static_cast<int>(b / wB),
                       static_cast<int>(b % wB), sb[a]});
  }
  return matches;
}

}  // namespace superncn
