#include "matcher/similarity.h"

#include "matcher/feature_network.h"

namespace superncn {

torch::Tensor Similarities(const torch::Tensor& rows, const torch::Tensor& columns) {
  CheckShape(rows, {-1, -1}, "Similarities rows");
  CheckShape(columns, {1, rows.size(1), -1, -1}, "Similarities columns");
  const int64_t r = rows.size(0), c = rows.size(1);
  return torch::conv2d(columns, rows.reshape({r, c, 1, 1})).view({r, columns.size(2) * columns.size(3)});
}

torch::Tensor AsColumns(const torch::Tensor& vectors) {
  CheckShape(vectors, {-1, -1}, "AsColumns vectors");
  return vectors.t().contiguous().view({1, vectors.size(1), vectors.size(0), 1});
}

}  // namespace superncn
