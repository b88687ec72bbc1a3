#include "matcher/sparse_consensus.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include "matcher/feature_network.h"

namespace superncn {
namespace {

torch::Tensor FloorDiv(const torch::Tensor& x, int64_t d) { return x.div(d, "floor"); }

// The maximum of x [S] over the sites of each of `groups` groups (group [S] int64; -inf for an empty group). The
// argmax is found by a loop on the CPU (libtorch 1.13's scatter_reduce "amax" is beta and warns), the values are
// gathered by index, so gradients reach the maxima.
torch::Tensor GroupMax(const torch::Tensor& x, const torch::Tensor& group, int64_t groups) {
  const torch::Tensor xc = x.detach().to(torch::kCPU, torch::kFloat).contiguous();
  const torch::Tensor gc = group.to(torch::kCPU).contiguous();
  const float* xv = xc.data_ptr<float>();
  const int64_t* gv = gc.data_ptr<int64_t>();
  std::vector<int64_t> best(groups, -1);
  for (int64_t s = 0; s < xc.size(0); ++s) {
    int64_t& b = best[gv[s]];
    if (b < 0 || xv[s] > xv[b]) b = s;
  }
  const torch::Tensor index = torch::tensor(best, torch::kLong).to(x.device());
  const torch::Tensor found = index >= 0;
  return torch::where(found, x.index_select(0, index.clamp_min(0)),
                      torch::full({groups}, -std::numeric_limits<float>::infinity(), x.options()));
}

// Both stacks of the symmetric mode in one pass: the first layer's output channels are [conv | swapped conv] of the
// same input, later layers are block-diagonal over the two stacks' channels, so every gather serves both.
std::pair<torch::Tensor, torch::Tensor> SymmetricLayerWeights(const Conv4d& layer, bool first) {
  const torch::Tensor& w = layer->weight;  // [Cout, Cin, k, k, k, k]
  const torch::Tensor swapped = w.permute({0, 1, 4, 5, 2, 3});  // the A and B kernel axes exchanged
  const torch::Tensor bias = torch::cat({layer->bias, layer->bias});
  if (first) return {torch::cat({w, swapped}), bias};
  const torch::Tensor zeros = torch::zeros_like(w);
  return {torch::cat({torch::cat({w, zeros}, 1), torch::cat({zeros, swapped}, 1)}), bias};  // [2Cout, 2Cin, ...]
}

}  // namespace

void SparseConsensusOptions::Check() const {
  if (num_neighbours < 1) throw std::invalid_argument("SparseConsensusOptions::num_neighbours must be >= 1");
  if (block_rows < 1) throw std::invalid_argument("SparseConsensusOptions::block_rows must be >= 1");
  if (block_sites < 1) throw std::invalid_argument("SparseConsensusOptions::block_sites must be >= 1");
}

SparseVolume KnnCorrelation(const torch::Tensor& dA, const torch::Tensor& dB, const SparseConsensusOptions& options) {
  options.Check();
  CheckShape(dA, {1, -1, -1, -1}, "KnnCorrelation dA");
  CheckShape(dB, {1, dA.size(1), -1, -1}, "KnnCorrelation dB");
  SparseVolume v;
  v.hA = dA.size(2), v.wA = dA.size(3), v.hB = dB.size(2), v.wB = dB.size(3);
  const int64_t C = dA.size(1), nA = v.cells_a(), nB = v.cells_b();
  const torch::Tensor a = dA.reshape({C, nA}).t();  // [nA, C]
  const int64_t kb = std::min<int64_t>(options.num_neighbours, nB), ka = std::min<int64_t>(options.num_neighbours, nA);
  const auto index_options = torch::TensorOptions().dtype(torch::kLong).device(dA.device());
  std::vector<torch::Tensor> keys, values;  // site key a * nB + b and its correlation
  torch::Tensor column_values, column_rows;  // [nB, <= ka]: the best A cells of each B cell among the rows so far
  for (int64_t r0 = 0; r0 < nA; r0 += options.block_rows) {
    const int64_t r1 = std::min(nA, r0 + options.block_rows);
    // [r, nB], as a 1x1 convolution of dB with the block's rows as filters: libtorch's CPU convolutions run at 4-5x
    // the throughput of its matrix product here (bench/results/2026-12-17-sparse/PAIR_BENCHMARK.md).
    const torch::Tensor similarity = torch::conv2d(dB, a.slice(0, r0, r1).reshape({r1 - r0, C, 1, 1})).view({r1 - r0, nB});
    const auto [row_values, row_columns] = similarity.topk(kb, 1);  // [r, kb]
    keys.push_back((torch::arange(r0, r1, index_options).unsqueeze(1) * nB + row_columns).reshape(-1));
    values.push_back(row_values.reshape(-1));
    // Each B cell's best rows of this block, from a transposed copy: topk along a strided axis is several times
    // slower than along a contiguous one.
    auto [best_values, best_rows] = similarity.t().contiguous().topk(std::min(ka, r1 - r0), 1);  // [nB, k']
    best_rows = best_rows + r0;
    if (column_values.defined()) {
      best_values = torch::cat({column_values, best_values}, 1);
      best_rows = torch::cat({column_rows, best_rows}, 1);
    }
    if (best_values.size(1) > ka) {
      auto [top_values, top] = best_values.topk(ka, 1);
      best_rows = best_rows.gather(1, top);
      best_values = top_values;
    }
    column_values = best_values;
    column_rows = best_rows;
  }
  keys.push_back((column_rows * nB + torch::arange(nB, index_options).unsqueeze(1)).reshape(-1));
  values.push_back(column_values.reshape(-1));
  // A site found from both sides was read from the same similarity entry: keep one.
  const auto [sorted, order] = torch::cat(keys).sort();
  torch::Tensor first = torch::ones_like(sorted, torch::kBool);
  first.slice(0, 1).copy_(sorted.slice(0, 1) != sorted.slice(0, 0, -1));
  const torch::Tensor site_keys = sorted.masked_select(first);
  v.a = FloorDiv(site_keys, nB);
  v.b = site_keys.remainder(nB);
  v.values = torch::cat(values).index_select(0, order.masked_select(first)).unsqueeze(1);
  return v;
}

torch::Tensor SubmanifoldNeighbours(const SparseVolume& v, int kernel_size) {
  if (kernel_size < 1 || kernel_size % 2 == 0) throw std::invalid_argument("SubmanifoldNeighbours: kernel_size must be odd");
  const int64_t S = v.size(), p = kernel_size / 2, k = kernel_size, taps = k * k * k * k;
  torch::Tensor out = torch::empty({S, taps}, torch::kLong);
  const torch::Tensor ac = v.a.to(torch::kCPU).contiguous(), bc = v.b.to(torch::kCPU).contiguous();
  const int64_t* a = ac.data_ptr<int64_t>();
  const int64_t* b = bc.data_ptr<int64_t>();
  // Sites are sorted by (a, b): those of A cell i are [first[i], first[i + 1]), sorted by b.
  std::vector<int64_t> first(v.cells_a() + 1, 0);
  for (int64_t s = 0; s < S; ++s) ++first[a[s] + 1];
  for (int64_t i = 0; i < v.cells_a(); ++i) first[i + 1] += first[i];
  int64_t* table = out.data_ptr<int64_t>();
  for (int64_t s = 0; s < S; ++s) {
    const int64_t ia = a[s] / v.wA, ja = a[s] % v.wA, ib = b[s] / v.wB, jb = b[s] % v.wB;
    int64_t* row = table + s * taps;
    for (int64_t da = -p; da <= p; ++da) {
      for (int64_t dc = -p; dc <= p; ++dc) {
        const int64_t i = ia + da, j = ja + dc;
        const bool a_inside = i >= 0 && i < v.hA && j >= 0 && j < v.wA;
        const int64_t* begin = a_inside ? b + first[i * v.wA + j] : nullptr;
        const int64_t* end = a_inside ? b + first[i * v.wA + j + 1] : nullptr;
        for (int64_t de = -p; de <= p; ++de) {
          for (int64_t dg = -p; dg <= p; ++dg) {
            const int64_t u = ib + de, w = jb + dg;
            int64_t found = S;  // the zero row: inactive or outside the volume
            if (a_inside && u >= 0 && u < v.hB && w >= 0 && w < v.wB) {
              const int64_t* it = std::lower_bound(begin, end, u * v.wB + w);
              if (it != end && *it == u * v.wB + w) found = it - b;
            }
            *row++ = found;
          }
        }
      }
    }
  }
  return out.to(v.a.device());
}

torch::Tensor SparseConv4d(const torch::Tensor& values, const torch::Tensor& neighbours, const torch::Tensor& weight,
                           const torch::Tensor& bias, int64_t block_sites) {
  CheckShape(weight, {-1, -1, -1, -1, -1, -1}, "SparseConv4d weight");
  const int64_t cout = weight.size(0), cin = weight.size(1), k = weight.size(2), taps = k * k * k * k;
  CheckShape(values, {-1, cin}, "SparseConv4d values");
  CheckShape(neighbours, {values.size(0), taps}, "SparseConv4d neighbours");
  CheckShape(bias, {cout}, "SparseConv4d bias");
  if (block_sites < 1) throw std::invalid_argument("SparseConv4d: block_sites must be >= 1");
  const int64_t S = values.size(0);
  if (S == 0) return torch::empty({0, cout}, values.options());
  // Row S is the zero every inactive neighbour reads. Each block moves S x taps x min(Cin, Cout) numbers: with
  // Cin <= Cout the neighbours' inputs are gathered and multiplied by the kernel; otherwise every site's input is
  // multiplied first (its contribution to each output at each offset) and those contributions are gathered.
  const torch::Tensor zero_row = torch::zeros({1, cin}, values.options());
  std::vector<torch::Tensor> blocks;
  if (cin <= cout) {
    const torch::Tensor padded = torch::cat({values, zero_row});
    const torch::Tensor w = weight.permute({2, 3, 4, 5, 1, 0}).reshape({taps * cin, cout});  // [(offset, Cin), Cout]
    for (int64_t s0 = 0; s0 < S; s0 += block_sites) {
      const int64_t s1 = std::min(S, s0 + block_sites);
      const torch::Tensor gathered =
          padded.index_select(0, neighbours.slice(0, s0, s1).reshape(-1)).view({s1 - s0, taps * cin});
      blocks.push_back(torch::addmm(bias, gathered, w));
    }
  } else {
    const torch::Tensor w = weight.permute({1, 2, 3, 4, 5, 0}).reshape({cin, taps * cout});  // [Cin, (offset, Cout)]
    // contributions[t, o * Cout + c]: what site t adds to output c of the site that sees it at offset o.
    const torch::Tensor contributions = torch::cat({values, zero_row}).mm(w).view(-1);
    const auto index_options = neighbours.options();
    const torch::Tensor slot = (torch::arange(taps, index_options).unsqueeze(1) * cout +
                                torch::arange(cout, index_options).unsqueeze(0)).unsqueeze(0);  // [1, taps, Cout]
    for (int64_t s0 = 0; s0 < S; s0 += block_sites) {
      const int64_t s1 = std::min(S, s0 + block_sites);
      const torch::Tensor index = neighbours.slice(0, s0, s1).unsqueeze(2) * (taps * cout) + slot;  // [n, taps, Cout]
      blocks.push_back(contributions.index_select(0, index.reshape(-1)).view({s1 - s0, taps, cout}).sum(1) + bias);
    }
  }
  return blocks.size() == 1 ? blocks[0] : torch::cat(blocks);
}

torch::Tensor SparseMutualMatching(const SparseVolume& v) {
  CheckShape(v.values, {v.size(), 1}, "SparseMutualMatching values");
  const torch::Tensor x = v.values.squeeze(1);
  const torch::Tensor ma = GroupMax(x, v.b, v.cells_b()).index_select(0, v.b);  // best A of each site's B cell
  const torch::Tensor mb = GroupMax(x, v.a, v.cells_a()).index_select(0, v.a);
  return (x * (x / (ma + 1e-5)) * (x / (mb + 1e-5))).unsqueeze(1);
}

SparseVolume SparseConsensus(const NeighbourhoodConsensus& nc, SparseVolume v, int64_t block_sites) {
  CheckShape(v.values, {v.size(), 1}, "SparseConsensus values");
  const bool symmetric = nc->options().symmetric;
  std::map<int64_t, torch::Tensor> neighbours;  // per kernel size
  torch::Tensor x = SparseMutualMatching(v);
  const std::vector<Conv4d>& layers = nc->layers();
  for (size_t i = 0; i < layers.size(); ++i) {
    const int64_t k = layers[i]->weight.size(2);
    if (!neighbours.count(k)) neighbours[k] = SubmanifoldNeighbours(v, static_cast<int>(k));
    const auto [w, bias] = symmetric ? SymmetricLayerWeights(layers[i], i == 0)
                                     : std::make_pair(layers[i]->weight, layers[i]->bias);
    x = torch::relu(SparseConv4d(x, neighbours[k], w, bias, block_sites));
  }
  v.values = symmetric ? x.slice(1, 0, 1) + x.slice(1, 1, 2) : x;  // conv(x) + swap(conv(swap(x)))
  v.values = SparseMutualMatching(v);
  return v;
}

std::vector<CellMatch> SparseMutualCellMatches(const SparseVolume& v, float min_score) {
  CheckShape(v.values, {v.size(), 1}, "SparseMutualCellMatches values");
  const torch::Tensor values = v.values.select(1, 0).to(torch::kCPU, torch::kFloat).contiguous();
  const torch::Tensor a = v.a.cpu().contiguous(), b = v.b.cpu().contiguous();
  const auto x = values.accessor<float, 1>();
  const auto sa = a.accessor<int64_t, 1>();
  const auto sb = b.accessor<int64_t, 1>();
  const int64_t nA = v.cells_a(), nB = v.cells_b();
  constexpr float kLowest = -std::numeric_limits<float>::infinity();
  std::vector<float> row_max(nA, kLowest), column_max(nB, kLowest);
  std::vector<int64_t> row_best(nA, -1), column_best(nB, -1), row_count(nA, 0);
  for (int64_t s = 0; s < v.size(); ++s) {  // strict '>' in site order: ties go to the first cell, as torch's max
    if (x[s] > row_max[sa[s]]) row_max[sa[s]] = x[s], row_best[sa[s]] = sb[s];
    if (x[s] > column_max[sb[s]]) column_max[sb[s]] = x[s], column_best[sb[s]] = sa[s];
    ++row_count[sa[s]];
  }
  // Softmax over all B cells of a row, the inactive ones at 0, shifted by the row's maximum for range.
  std::vector<double> shift(nA), denominator(nA);
  for (int64_t i = 0; i < nA; ++i) {
    shift[i] = std::max(0.0, static_cast<double>(row_max[i]));
    denominator[i] = static_cast<double>(nB - row_count[i]) * std::exp(-shift[i]);
  }
  for (int64_t s = 0; s < v.size(); ++s) denominator[sa[s]] += std::exp(x[s] - shift[sa[s]]);
  std::vector<CellMatch> matches;
  for (int64_t i = 0; i < nA; ++i) {
    const int64_t j = row_best[i];
    if (j < 0 || row_max[i] <= 0 || column_best[j] != i) continue;  // a row without support matches nothing
    const float score = static_cast<float>(std::exp(row_max[i] - shift[i]) / denominator[i]);
    if (score < min_score) continue;
    matches.push_back({static_cast<int>(i / v.wA), static_cast<int>(i % v.wA), static_cast<int>(j / v.wB),
                       static_cast<int>(j % v.wB), score});
  }
  return matches;
}

namespace {

// Mean over the groups of each group's best softmax probability, its inactive members (of `members` per group) at 0.
torch::Tensor MeanBestSoftmax(const torch::Tensor& x, const torch::Tensor& group, int64_t groups, int64_t members) {
  const torch::Tensor best = GroupMax(x, group, groups);                   // [groups], with gradients
  const torch::Tensor shift = best.detach().clamp_min(0);                 // for range only
  const torch::Tensor active = torch::zeros({groups}, x.options()).index_add(0, group, torch::ones_like(x));
  const torch::Tensor sum = torch::zeros({groups}, x.options()).index_add(0, group, torch::exp(x - shift.index_select(0, group)));
  const torch::Tensor denominator = sum + (members - active) * torch::exp(-shift);
  return (torch::exp(best - shift) / denominator).mean();
}

}  // namespace

torch::Tensor SparseMatchScore(const SparseVolume& v) {
  CheckShape(v.values, {v.size(), 1}, "SparseMatchScore values");
  const torch::Tensor x = v.values.squeeze(1);
  return 0.5 * (MeanBestSoftmax(x, v.b, v.cells_b(), v.cells_a()) + MeanBestSoftmax(x, v.a, v.cells_a(), v.cells_b()));
}

torch::Tensor ToDense(const SparseVolume& v) {
  CheckShape(v.values, {v.size(), -1}, "ToDense values");
  const int64_t C = v.values.size(1);
  torch::Tensor dense = torch::zeros({C, v.cells_a() * v.cells_b()}, v.values.options());
  dense.index_put_({torch::indexing::Slice(), v.a * v.cells_b() + v.b}, v.values.t());
  return dense.view({1, C, v.hA, v.wA, v.hB, v.wB});
}

}  // namespace superncn
