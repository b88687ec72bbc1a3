#include "matcher/sparse_consensus.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>

#include "matcher/feature_network.h"
#include "matcher/similarity.h"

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

// Inference's convolution: out[s] = bias + sum over the active neighbours n = neighbours[s, o] of W_o^T x[n], with
// W_o = weight[:, :, o] as [Cin, Cout]. The differentiable path multiplies all taps x Cin x Cout weights for every
// site; here only the active neighbours' inputs are (a few of the 81 taps). The same numbers up to the order of the
// additions.
torch::Tensor SparseConv4dInference(const torch::Tensor& values, const torch::Tensor& neighbours,
                                    const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t S = values.size(0), cout = weight.size(0), cin = weight.size(1), taps = neighbours.size(1);
  // The innermost loop runs over the larger of Cin and Cout, contiguous, so that it vectorises.
  const bool over_outputs = cout >= cin;
  const torch::Tensor w = (over_outputs ? weight.permute({2, 3, 4, 5, 1, 0}) : weight.permute({2, 3, 4, 5, 0, 1}))
                              .reshape({taps, -1})
                              .contiguous();  // [taps, Cin x Cout] or [taps, Cout x Cin]
  const torch::Tensor x = values.contiguous(), table = neighbours.contiguous(), bias_values = bias.contiguous();
  torch::Tensor out = torch::empty({S, cout}, values.options());
  const float* input = x.data_ptr<float>();
  const int64_t* nb = table.data_ptr<int64_t>();
  const float* kernel = w.data_ptr<float>();
  const float* b = bias_values.data_ptr<float>();
  float* result = out.data_ptr<float>();
  // Per output, the input channels with a nonzero weight at some tap: the symmetric mode's block-diagonal layers
  // read half of them.
  std::vector<int64_t> channel_begin(cout, 0), channel_end(cout, cin);
  if (!over_outputs) {
    const torch::Tensor used = weight.ne(0).any(-1).any(-1).any(-1).any(-1).contiguous();  // [Cout, Cin]
    const bool* u = used.data_ptr<bool>();
    for (int64_t j = 0; j < cout; ++j) {
      while (channel_begin[j] < cin && !u[j * cin + channel_begin[j]]) ++channel_begin[j];
      while (channel_end[j] > channel_begin[j] && !u[j * cin + channel_end[j] - 1]) --channel_end[j];
    }
  }
  at::parallel_for(0, S, 512, [&](int64_t begin, int64_t end) {
    for (int64_t s = begin; s < end; ++s) {
      float* acc = result + s * cout;
      std::copy(b, b + cout, acc);
      const int64_t* row = nb + s * taps;
      for (int64_t o = 0; o < taps; ++o) {
        if (row[o] == S) continue;  // inactive or outside: the zero-filled volume adds nothing
        const float* in = input + row[o] * cin;
        const float* w_o = kernel + o * cin * cout;
        if (over_outputs) {
          for (int64_t c = 0; c < cin; ++c) {
            const float v = in[c];
            const float* w_oc = w_o + c * cout;
            for (int64_t j = 0; j < cout; ++j) acc[j] += v * w_oc[j];
          }
        } else {
          for (int64_t j = 0; j < cout; ++j) {
            const float* w_oj = w_o + j * cin;
            float sum = 0;
            for (int64_t c = channel_begin[j]; c < channel_end[j]; ++c) sum += in[c] * w_oj[c];
            acc[j] += sum;
          }
        }
      }
    }
  });
  return out;
}

// The k largest entries of each column of a matrix that arrives in row blocks, kept as it streams: one pass over
// each block in row order with a per-column threshold (most entries fail it at once), instead of a transposed copy
// and a top-k of it per block. Ties keep the earlier row.
class ColumnTopK {
 public:
  ColumnTopK(int64_t columns, int64_t k)
      : columns_(columns),
        k_(k),
        count_(columns, 0),
        values_(columns * k),
        rows_(columns * k),
        threshold_(columns, -std::numeric_limits<float>::infinity()) {}

  // block [r, columns] holds the rows first_row .. first_row + r - 1.
  void Add(const torch::Tensor& block, int64_t first_row) {
    const torch::Tensor c = block.to(torch::kCPU, torch::kFloat).contiguous();
    const float* x = c.data_ptr<float>();
    const int64_t r = c.size(0);
    at::parallel_for(0, columns_, 256, [&](int64_t begin, int64_t end) {
      for (int64_t i = 0; i < r; ++i) {
        const float* row = x + i * columns_;
        for (int64_t j = begin; j < end; ++j) {
          // The threshold is -inf until k rows are in; written so that a NaN entry is taken too (as topk does).
          if (!(row[j] <= threshold_[j])) Insert(j, row[j], first_row + i);
        }
      }
    });
  }

  // The rows of each column's k largest entries, [columns, k] in no particular order; every column must have seen
  // at least k rows.
  torch::Tensor Rows() const {
    return torch::from_blob(const_cast<int64_t*>(rows_.data()), {columns_, k_}, torch::kLong).clone();
  }

 private:
  void Insert(int64_t j, float value, int64_t row) {
    float* v = values_.data() + j * k_;
    int64_t* r = rows_.data() + j * k_;
    int64_t slot = count_[j];
    if (slot < k_) {
      ++count_[j];
    } else {
      slot = std::min_element(v, v + k_) - v;  // the smallest of the k goes
    }
    v[slot] = value;
    r[slot] = row;
    threshold_[j] = count_[j] < k_ ? -std::numeric_limits<float>::infinity() : *std::min_element(v, v + k_);
  }

  int64_t columns_, k_;
  std::vector<int64_t> count_;
  std::vector<float> values_;
  std::vector<int64_t> rows_;
  std::vector<float> threshold_;
};

// Both stacks of the symmetric mode in one pass: the first layer's output channels are [conv | swapped conv] of the
// same input, later layers are block-diagonal over the two stacks' channels, so every gather serves both.
std::pair<torch::Tensor, torch::Tensor> SymmetricLayerWeights(const Conv4d& layer, bool first) {
  const torch::Tensor& w = layer->weight;                       // [Cout, Cin, k, k, k, k]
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
  std::vector<torch::Tensor> keys;  // site key a * nB + b
  ColumnTopK columns(nB, ka);       // each B cell's best A cells among the rows so far
  for (int64_t r0 = 0; r0 < nA; r0 += options.block_rows) {
    const int64_t r1 = std::min(nA, r0 + options.block_rows);
    const torch::Tensor similarity = Similarities(a.slice(0, r0, r1), dB);  // [r, nB]
    const torch::Tensor row_columns = std::get<1>(similarity.topk(kb, 1));  // [r, kb]
    keys.push_back((torch::arange(r0, r1, index_options).unsqueeze(1) * nB + row_columns).reshape(-1));
    columns.Add(similarity, r0);
  }
  const torch::Tensor column_rows = columns.Rows().to(dA.device());  // [nB, ka]
  keys.push_back((column_rows * nB + torch::arange(nB, index_options).unsqueeze(1)).reshape(-1));
  // A site found from both sides appears once.
  const torch::Tensor sorted = std::get<0>(torch::cat(keys).sort());
  torch::Tensor first = torch::ones_like(sorted, torch::kBool);
  first.slice(0, 1).copy_(sorted.slice(0, 1) != sorted.slice(0, 0, -1));
  const torch::Tensor site_keys = sorted.masked_select(first);
  v.a = FloorDiv(site_keys, nB);
  v.b = site_keys.remainder(nB);
  // Each site's value is the dot product of its two descriptors, in blocks of sites (differentiable in both maps).
  const torch::Tensor b = dB.reshape({C, nB}).t();  // [nB, C]
  std::vector<torch::Tensor> site_values;
  for (int64_t s0 = 0; s0 < v.size(); s0 += options.block_sites) {
    const int64_t s1 = std::min(v.size(), s0 + options.block_sites);
    site_values.push_back(
        (a.index_select(0, v.a.slice(0, s0, s1)) * b.index_select(0, v.b.slice(0, s0, s1))).sum(1, /*keepdim=*/true));
  }
  v.values = site_values.empty() ? torch::empty({0, 1}, dA.options()) : torch::cat(site_values);
  return v;
}

torch::Tensor SubmanifoldNeighbours(const SparseVolume& v, int kernel_size) {
  if (kernel_size < 1 || kernel_size % 2 == 0)
    throw std::invalid_argument("SubmanifoldNeighbours: kernel_size must be odd");
  const int64_t S = v.size(), p = kernel_size / 2, k = kernel_size, taps = k * k * k * k, nB = v.cells_b();
  torch::Tensor out = torch::empty({S, taps}, torch::kLong);
  const torch::Tensor ac = v.a.to(torch::kCPU).contiguous(), bc = v.b.to(torch::kCPU).contiguous();
  const int64_t* a = ac.data_ptr<int64_t>();
  const int64_t* b = bc.data_ptr<int64_t>();
  // Sites are sorted by (a, b): those of A cell i are [first[i], first[i + 1]).
  std::vector<int64_t> first(v.cells_a() + 1, 0);
  for (int64_t s = 0; s < S; ++s) ++first[a[s] + 1];
  for (int64_t i = 0; i < v.cells_a(); ++i) first[i + 1] += first[i];
  int64_t* table = out.data_ptr<int64_t>();
  // Per A cell: the sites of its k x k neighbouring A cells are written into one B-indexed lookup per A offset, so
  // each of its sites finds every neighbour in constant time; the entries are reset before the next cell.
  at::parallel_for(0, v.cells_a(), 16, [&](int64_t cell_begin, int64_t cell_end) {
    std::vector<int64_t> lookup(static_cast<size_t>(k * k * nB), S);  // S: the zero row
    // Writes the sites of the A cells around (ia, ja) into their offsets' lookups (or resets them to S).
    const auto fill = [&](int64_t ia, int64_t ja, bool reset) {
      for (int64_t da = -p; da <= p; ++da) {
        for (int64_t dc = -p; dc <= p; ++dc) {
          const int64_t i = ia + da, j = ja + dc;
          if (i < 0 || i >= v.hA || j < 0 || j >= v.wA) continue;
          int64_t* row = lookup.data() + ((da + p) * k + dc + p) * nB;
          for (int64_t s = first[i * v.wA + j]; s < first[i * v.wA + j + 1]; ++s) row[b[s]] = reset ? S : s;
        }
      }
    };
    for (int64_t cell = cell_begin; cell < cell_end; ++cell) {
      if (first[cell] == first[cell + 1]) continue;
      const int64_t ia = cell / v.wA, ja = cell % v.wA;
      fill(ia, ja, false);
      for (int64_t s = first[cell]; s < first[cell + 1]; ++s) {
        const int64_t ib = b[s] / v.wB, jb = b[s] % v.wB;
        int64_t* entry = table + s * taps;
        for (int64_t o = 0; o < k * k; ++o) {
          const int64_t* row = lookup.data() + o * nB;
          for (int64_t de = -p; de <= p; ++de) {
            for (int64_t dg = -p; dg <= p; ++dg) {
              const int64_t u = ib + de, w = jb + dg;
              *entry++ = u >= 0 && u < v.hB && w >= 0 && w < v.wB ? row[u * v.wB + w] : S;
            }
          }
        }
      }
      fill(ia, ja, true);
    }
  });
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
  const bool differentiable =
      torch::GradMode::is_enabled() && (values.requires_grad() || weight.requires_grad() || bias.requires_grad());
  const auto is_cpu_float = [](const torch::Tensor& t) {
    return t.device().is_cpu() && t.scalar_type() == torch::kFloat;
  };
  if (!differentiable && is_cpu_float(values) && is_cpu_float(weight) && is_cpu_float(bias) &&
      neighbours.device().is_cpu()) {
    return SparseConv4dInference(values, neighbours, weight, bias);
  }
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
    const torch::Tensor slot =
        (torch::arange(taps, index_options).unsqueeze(1) * cout + torch::arange(cout, index_options).unsqueeze(0))
            .unsqueeze(0);  // [1, taps, Cout]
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
    const auto [w, bias] =
        symmetric ? SymmetricLayerWeights(layers[i], i == 0) : std::make_pair(layers[i]->weight, layers[i]->bias);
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
  const torch::Tensor best = GroupMax(x, group, groups);   // [groups], with gradients
  const torch::Tensor shift = best.detach().clamp_min(0);  // for range only
  const torch::Tensor active = torch::zeros({groups}, x.options()).index_add(0, group, torch::ones_like(x));
  const torch::Tensor sum =
      torch::zeros({groups}, x.options()).index_add(0, group, torch::exp(x - shift.index_select(0, group)));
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
