// All dot products of one set of vectors with another, the inner loop of every candidate search (NC's k-NN, SIFT's
// mutual nearest neighbours), as a 1x1 convolution: libtorch's CPU convolutions (oneDNN) run it at several times
// the throughput of its matrix product (bench/results/2026-12-17-sparse/PAIR_BENCHMARK.md).
#pragma once

#include <torch/torch.h>

namespace superncn {

// rows [R, C], columns [1, C, h, w] (a map, or [1, C, N, 1] for a list) -> [R, h * w]: entry (r, j) is the dot
// product of row r with column j (row-major over h, w). Differentiable.
torch::Tensor Similarities(const torch::Tensor& rows, const torch::Tensor& columns);

// A list of vectors [N, C] as Similarities' columns, [1, C, N, 1].
torch::Tensor AsColumns(const torch::Tensor& vectors);

}  // namespace superncn
