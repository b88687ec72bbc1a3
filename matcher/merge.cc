#include "matcher/merge.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace superncn {

void MergeOptions::Check() const {
  if (neighbour_radius < 0 || neighbour_radius > 3)
    throw std::invalid_argument("MergeOptions::neighbour_radius must be in [0, 3]");
  if (!(max_ratio > 0 && max_ratio <= 1)) throw std::invalid_argument("MergeOptions::max_ratio must be in (0, 1]");
}

std::vector<KeypointMatch> MergeCellMatches(const std::vector<CellMatch>& cell_matches, const CellKeypoints& a,
                                            const CellKeypoints& b, const MergeOptions& options) {
  options.Check();
  if (a.dim != b.dim || a.dim <= 0)
    throw std::invalid_argument("MergeCellMatches: descriptor dimensions differ or are 0");
  const int d = a.dim, r = options.neighbour_radius;
  auto dot = [d](const float* x, const float* y) {
    float s = 0;
    for (int i = 0; i < d; ++i) s += x[i] * y[i];
    return s;
  };
  std::vector<KeypointMatch> proposals;
  std::vector<int> cand_b;
  std::vector<float> sim;
  for (const CellMatch& m : cell_matches) {
    const auto& cand_a = a.by_cell[m.a_row * a.cells_w + m.a_col];
    cand_b.clear();
    for (int dr = -r; dr <= r; ++dr) {
      for (int dc = -r; dc <= r; ++dc) {
        const int br = m.b_row + dr, bc = m.b_col + dc;
        if (br < 0 || bc < 0 || br >= b.cells_h || bc >= b.cells_w) continue;
        const auto& kb = b.by_cell[br * b.cells_w + bc];
        cand_b.insert(cand_b.end(), kb.begin(), kb.end());
      }
    }
    if (cand_a.empty() || cand_b.empty()) continue;
    const size_t na = cand_a.size(), nb = cand_b.size();
    sim.assign(na * nb, 0);
    for (size_t i = 0; i < na; ++i) {
      for (size_t j = 0; j < nb; ++j) {
        sim[i * nb + j] =
            dot(&a.descriptors[static_cast<size_t>(cand_a[i]) * d], &b.descriptors[static_cast<size_t>(cand_b[j]) * d]);
      }
    }
    for (size_t i = 0; i < na; ++i) {
      const size_t j = std::max_element(sim.begin() + i * nb, sim.begin() + (i + 1) * nb) - (sim.begin() + i * nb);
      size_t best_i = 0;
      for (size_t ii = 1; ii < na; ++ii) {
        if (sim[ii * nb + j] > sim[best_i * nb + j]) best_i = ii;
      }
      if (best_i != i || sim[i * nb + j] < options.min_similarity) continue;  // mutual nearest neighbours only
      if (options.max_ratio < 1 && nb > 1) {
        float second = -2;
        for (size_t jj = 0; jj < nb; ++jj) {
          if (jj != j) second = std::max(second, sim[i * nb + jj]);
        }
        // Unit descriptors: distance^2 = 2 - 2 similarity.
        const float d1 = std::sqrt(std::max(0.0f, 2 - 2 * sim[i * nb + j])),
                    d2 = std::sqrt(std::max(0.0f, 2 - 2 * second));
        if (d1 >= options.max_ratio * d2) continue;
      }
      proposals.push_back(
          {static_cast<uint32_t>(cand_a[i]), static_cast<uint32_t>(cand_b[j]), m.score * sim[i * nb + j]});
    }
  }
  // One-to-one over the whole pair: a keypoint can be proposed by several cell matches (neighbour search).
  std::stable_sort(proposals.begin(), proposals.end(),
                   [](const KeypointMatch& x, const KeypointMatch& y) { return x.score > y.score; });
  std::vector<bool> used_a(a.size(), false), used_b(b.size(), false);
  std::vector<KeypointMatch> out;
  for (const auto& p : proposals) {
    if (used_a[p.idx_a] || used_b[p.idx_b]) continue;
    used_a[p.idx_a] = used_b[p.idx_b] = true;
    out.push_back(p);
  }
  std::sort(out.begin(), out.end(), [](const KeypointMatch& x, const KeypointMatch& y) { return x.idx_a < y.idx_a; });
  return out;
}

}  // namespace superncn
