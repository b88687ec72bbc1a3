#include "matcher/merge.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace superncn {

void MergeOptions::Check() const {
  if (neighbour_radius < 0 || neighbour_radius > 3) throw std::invalid_argument("MergeOptions::neighbour_radius must be in [0, 3]");
  if (!(max_ratio > 0 && max_ratio <= 1)) throw std::invalid_argument("MergeOptions::max_ratio must be in (0, 1]");
}

KeypointRefinement ParseKeypointRefinement(const std::string& name) {
  if (name == "none") return KeypointRefinement::kNone;
  if (name == "parabola") return KeypointRefinement::kParabola;
  if (name == "centroid") return KeypointRefinement::kCentroid;
  throw std::invalid_argument("keypoint refinement must be none, parabola or centroid, not '" + name + "'");
}

namespace {

// The sub-pixel offset (dx, dy) of the argmax pixel (x, y) of prob [H, W].
void RefineOffset(const std::vector<float>& prob, int H, int W, int x, int y, KeypointRefinement refinement,
                  float* dx, float* dy) {
  *dx = *dy = 0;
  auto p = [&](int xx, int yy) { return prob[static_cast<size_t>(std::clamp(yy, 0, H - 1)) * W + std::clamp(xx, 0, W - 1)]; };
  if (refinement == KeypointRefinement::kParabola) {
    auto peak = [](float before, float at, float after) {
      const double l0 = std::log(std::max(before, 1e-12f)), l1 = std::log(std::max(at, 1e-12f)),
                   l2 = std::log(std::max(after, 1e-12f));
      const double curvature = l0 - 2 * l1 + l2;
      if (!(curvature < 0)) return 0.0f;  // not a peak along this axis
      return static_cast<float>(std::clamp(0.5 * (l0 - l2) / curvature, -0.5, 0.5));
    };
    *dx = peak(p(x - 1, y), p(x, y), p(x + 1, y));
    *dy = peak(p(x, y - 1), p(x, y), p(x, y + 1));
  } else if (refinement == KeypointRefinement::kCentroid) {
    double sum = 0, sx = 0, sy = 0;
    for (int oy = -1; oy <= 1; ++oy) {
      for (int ox = -1; ox <= 1; ++ox) {
        if (x + ox < 0 || x + ox >= W || y + oy < 0 || y + oy >= H) continue;
        const double v = p(x + ox, y + oy);
        sum += v;
        sx += v * ox;
        sy += v * oy;
      }
    }
    if (sum > 0) {
      *dx = static_cast<float>(sx / sum);
      *dy = static_cast<float>(sy / sum);
    }
  }
}

// The maximum of prob [H, W] over the (2r+1) x (2r+1) window around each pixel (clipped at the border); separable.
std::vector<float> WindowMaximum(const std::vector<float>& prob, int H, int W, int r) {
  std::vector<float> rows(prob.size()), out(prob.size());
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      float m = prob[static_cast<size_t>(y) * W + x];
      for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) m = std::max(m, prob[static_cast<size_t>(y) * W + xx]);
      rows[static_cast<size_t>(y) * W + x] = m;
    }
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      float m = rows[static_cast<size_t>(y) * W + x];
      for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy) m = std::max(m, rows[static_cast<size_t>(yy) * W + x]);
      out[static_cast<size_t>(y) * W + x] = m;
    }
  }
  return out;
}

}  // namespace

CellKeypoints SelectCellKeypoints(const std::vector<float>& prob, int H, int W, float threshold,
                                  KeypointRefinement refinement, int nms_radius) {
  if (H % 16 != 0 || W % 16 != 0 || prob.size() != static_cast<size_t>(H) * W) {
    throw std::invalid_argument("SelectCellKeypoints: prob must be H x W with H, W multiples of 16");
  }
  if (nms_radius < 0 || nms_radius > kMaxKeypointNmsRadius) {
    throw std::invalid_argument("SelectCellKeypoints: nms_radius must be in [0, " + std::to_string(kMaxKeypointNmsRadius) + "]");
  }
  const std::vector<float> window_max = nms_radius > 0 ? WindowMaximum(prob, H, W, nms_radius) : std::vector<float>();
  CellKeypoints k;
  k.cells_h = H / 16;
  k.cells_w = W / 16;
  k.by_cell.resize(static_cast<size_t>(k.cells_h) * k.cells_w);
  for (int cr = 0; cr < k.cells_h; ++cr) {
    for (int cc = 0; cc < k.cells_w; ++cc) {
      const int cell = cr * k.cells_w + cc;
      for (int q = 0; q < 4; ++q) {
        const int y0 = cr * 16 + (q / 2) * 8, x0 = cc * 16 + (q % 2) * 8;
        int best_y = y0, best_x = x0;
        float best = -1;
        for (int y = y0; y < y0 + 8; ++y) {
          for (int x = x0; x < x0 + 8; ++x) {
            const float p = prob[static_cast<size_t>(y) * W + x];
            if (nms_radius > 0 && p < window_max[static_cast<size_t>(y) * W + x]) continue;  // not a local maximum
            if (p > best) {  // strict: the first maximum in raster order wins, deterministically
              best = p;
              best_y = y;
              best_x = x;
            }
          }
        }
        if (best < 0 || best < threshold) continue;  // best < 0: no local maximum in the quadrant
        float dx = 0, dy = 0;
        RefineOffset(prob, H, W, best_x, best_y, refinement, &dx, &dy);
        k.by_cell[cell].push_back(k.size());
        k.xy.insert(k.xy.end(), {best_x + dx, best_y + dy});
        k.score.push_back(best);
        k.cell.push_back(cell);
      }
    }
  }
  return k;
}

CellKeypoints CellCentreKeypoints(int cells_h, int cells_w) {
  CellKeypoints k;
  k.cells_h = cells_h;
  k.cells_w = cells_w;
  k.by_cell.resize(static_cast<size_t>(cells_h) * cells_w);
  for (int cr = 0; cr < cells_h; ++cr) {
    for (int cc = 0; cc < cells_w; ++cc) {
      const int cell = cr * cells_w + cc;
      k.by_cell[cell].push_back(k.size());
      k.xy.insert(k.xy.end(), {cc * 16 + 7.5f, cr * 16 + 7.5f});  // centre of pixels 0..15
      k.score.push_back(1.0f);
      k.cell.push_back(cell);
    }
  }
  return k;
}

std::vector<KeypointMatch> MergeCellMatches(const std::vector<CellMatch>& cell_matches, const CellKeypoints& a,
                                            const CellKeypoints& b, const MergeOptions& options) {
  options.Check();
  if (a.dim != b.dim || a.dim <= 0) throw std::invalid_argument("MergeCellMatches: descriptor dimensions differ or are 0");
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
        sim[i * nb + j] = dot(&a.descriptors[static_cast<size_t>(cand_a[i]) * d], &b.descriptors[static_cast<size_t>(cand_b[j]) * d]);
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
        const float d1 = std::sqrt(std::max(0.0f, 2 - 2 * sim[i * nb + j])), d2 = std::sqrt(std::max(0.0f, 2 - 2 * second));
        if (d1 >= options.max_ratio * d2) continue;
      }
      proposals.push_back({static_cast<uint32_t>(cand_a[i]), static_cast<uint32_t>(cand_b[j]), m.score * sim[i * nb + j]});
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
