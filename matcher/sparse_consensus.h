// Sparse neighbourhood consensus (Sparse-NCNet, Rocco et al. 2020): the correlation volume of a pair is kept only at
// each cell's k most similar cells of the other image, in both directions, and NC runs as submanifold 4D
// convolutions on those sites (outputs only there, sums over active neighbours only). Time and memory grow with
// k x cells instead of cells^2, with the dense model's weights.
//
// One pair at a time (batch 1). A site is a pair of cells (a, b), a = row_A * wA + col_A, b = row_B * wB + col_B; the
// dense view of a volume is [1, C, hA, wA, hB, wB] with zeros at the inactive sites.
#pragma once

#include <torch/torch.h>

#include <vector>

#include "matcher/neighbourhood_consensus.h"

namespace superncn {

struct SparseVolume {
  int64_t hA = 0, wA = 0, hB = 0, wB = 0;
  torch::Tensor a;       // [S] int64, cell of A
  torch::Tensor b;       // [S] int64, cell of B
  torch::Tensor values;  // [S, C] float
  // Sites are sorted by a * cells_b() + b, without repeats.
  int64_t size() const { return a.defined() ? a.size(0) : 0; }
  int64_t cells_a() const { return hA * wA; }
  int64_t cells_b() const { return hB * wB; }
};

struct SparseConsensusOptions {
  // Each cell keeps its k most similar cells of the other image (Sparse-NCNet: 10).
  int num_neighbours = 10;
  // Rows of the similarity matrix the k-NN search holds at once (bounds its memory).
  int64_t block_rows = 1024;
  // Sites per gather-and-multiply block of a sparse convolution (bounds its memory).
  int64_t block_sites = 16384;

  // Throws std::invalid_argument naming the field.
  void Check() const;
};

// The union of each A cell's k most similar B cells and each B cell's k most similar A cells, valued by the dot
// product of the descriptors (the dense correlation at those sites; a site found from both sides appears once).
// dA [1, C, hA, wA], dB [1, C, hB, wB] -> values [S, 1].
SparseVolume KnnCorrelation(const torch::Tensor& dA, const torch::Tensor& dB, const SparseConsensusOptions& options);

// For every site, the index of its neighbour at each of the kernel_size^4 offsets of a Conv4d kernel (in the order
// of the weight's last four axes, (row_A, col_A, row_B, col_B), offsets -k/2..k/2), or S where that neighbour is
// inactive or outside the volume: [S, kernel_size^4] int64.
torch::Tensor SubmanifoldNeighbours(const SparseVolume& volume, int kernel_size);

// The Conv4d of the zero-filled volume read at the active sites: values [S, Cin], neighbours from
// SubmanifoldNeighbours, weight [Cout, Cin, k, k, k, k], bias [Cout] -> [S, Cout]. Differentiable.
torch::Tensor SparseConv4d(const torch::Tensor& values, const torch::Tensor& neighbours, const torch::Tensor& weight,
                           const torch::Tensor& bias, int64_t block_sites);

// NCNet's soft mutual filter over the active sites: values [S, 1] -> [S, 1]. Every row's and column's maximum is
// active (k-NN in both directions), so on KnnCorrelation's volume this equals the dense filter at those sites.
torch::Tensor SparseMutualMatching(const SparseVolume& volume);

// Stage 2 on a KnnCorrelation volume: mutual filter -> the NC stack of `nc` (symmetric as nc is) -> mutual filter.
SparseVolume SparseConsensus(const NeighbourhoodConsensus& nc, SparseVolume volume, int64_t block_sites);

// MutualCellMatches of the zero-filled dense volume (softmax over all B cells, inactive ones at 0), without it.
std::vector<CellMatch> SparseMutualCellMatches(const SparseVolume& volume, float min_score);

// NCNet's weak-supervision score (MatchScore) of the zero-filled volume, differentiable: 0.5 (mean over B cells of the
// best softmax over A + mean over A cells of the best softmax over B). values [S, 1] -> a scalar.
torch::Tensor SparseMatchScore(const SparseVolume& volume);

// The zero-filled dense view [1, C, hA, wA, hB, wB] (tests, small volumes).
torch::Tensor ToDense(const SparseVolume& volume);

}  // namespace superncn
