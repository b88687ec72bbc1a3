// Stage 2 of SuperNCN (NCNet): 4D correlation of the two 1/16 descriptor maps, soft mutual nearest-neighbour
// filtering, a stack of Conv4d + ReLU (symmetric in the two images), and filtering again.
// Axis order of every correlation volume: [B, 1, hA, wA, hB, wB].
#pragma once

#include <torch/torch.h>

#include <vector>

#include "matcher/cell_match.h"
#include "matcher/conv4d.h"

namespace superncn {

struct NeighbourhoodConsensusOptions {
  // Kernel size of each Conv4d layer (NCNet's InLoc setting: 3, 3).
  std::vector<int> kernel_sizes = {3, 3};
  // Output channels of each layer; the last must be 1.
  std::vector<int> channels = {16, 1};
  // conv(x) + swap(conv(swap(x))): the result does not depend on the order of the images.
  bool symmetric = true;

  void Check() const;
};

// c[b,0,i,j,k,l] = <fA[b,:,i,j], fB[b,:,k,l]>: fA [B,C,hA,wA], fB [B,C,hB,wB] -> [B,1,hA,wA,hB,wB].
torch::Tensor FeatureCorrelation(const torch::Tensor& fA, const torch::Tensor& fB);

// c * (c / max over A) * (c / max over B), the soft mutual nearest-neighbour filter of NCNet.
torch::Tensor MutualMatching(const torch::Tensor& corr);

class NeighbourhoodConsensusImpl : public torch::nn::Module {
 public:
  explicit NeighbourhoodConsensusImpl(const NeighbourhoodConsensusOptions& options);
  // corr: [B,1,hA,wA,hB,wB] -> filtered, same shape, >= 0.
  torch::Tensor forward(const torch::Tensor& corr);
  const NeighbourhoodConsensusOptions& options() const { return options_; }
  // The Conv4d layers in order (each followed by a ReLU): the sparse path applies their weights.
  const std::vector<Conv4d>& layers() const { return layers_; }

 private:
  torch::Tensor Stack(torch::Tensor x);
  NeighbourhoodConsensusOptions options_;
  std::vector<Conv4d> layers_;
};
TORCH_MODULE(NeighbourhoodConsensus);

// The full stage 2: correlation -> MutualMatching -> NeighbourhoodConsensus -> MutualMatching.
torch::Tensor ConsensusCorrelation(NeighbourhoodConsensus& nc, const torch::Tensor& dA, const torch::Tensor& dB);

// NCNet's weak-supervision score: 0.5 (mean over B cells of max over A of softmax_A + mean over A cells of max over B
// of softmax_B), per batch element: [B,1,hA,wA,hB,wB] -> [B].
torch::Tensor MatchScore(const torch::Tensor& corr);

// Mutual best cells (argmax in both directions) of a [1,1,hA,wA,hB,wB] volume, with the softmax score over B.
std::vector<CellMatch> MutualCellMatches(const torch::Tensor& corr, float min_score);

}  // namespace superncn
