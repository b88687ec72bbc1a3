#include "matcher/local_consistency.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>

#include "util/parallel.h"

namespace superncn {

void LocalConsistencyOptions::Check() const {
  if (!(max_residual >= 0) || !std::isfinite(max_residual)) {
    throw std::invalid_argument("LocalConsistencyOptions::max_residual must be >= 0 (0: off)");
  }
  if (num_neighbours < 3) throw std::invalid_argument("LocalConsistencyOptions::num_neighbours must be >= 3");
  if (!(radius > 0)) throw std::invalid_argument("LocalConsistencyOptions::radius must be > 0");
  if (min_support < 3 || min_support > num_neighbours) {
    throw std::invalid_argument("LocalConsistencyOptions::min_support must be in [3, num_neighbours]");
  }
  if (num_hypotheses < 1) throw std::invalid_argument("LocalConsistencyOptions::num_hypotheses must be >= 1");
  if (num_threads < 1) throw std::invalid_argument("LocalConsistencyOptions::num_threads must be >= 1");
}

namespace {

// Matches per chunk of the threads' work: the fits of a few hundred matches outweigh handing out a chunk.
constexpr int64_t kMatchesPerChunk = 256;

// b = M [a; 1], M row-major 2x3.
using Affine = std::array<double, 6>;

// Least-squares affine map of the listed correspondences (>= 3, not collinear); false when degenerate.
bool FitAffine(const std::vector<float>& xy_a, const std::vector<float>& xy_b, const std::vector<int>& idx, Affine* m) {
  // Normal equations for each output coordinate, centred for conditioning.
  double ca_x = 0, ca_y = 0, cb_x = 0, cb_y = 0;
  for (int i : idx) {
    ca_x += xy_a[2 * i], ca_y += xy_a[2 * i + 1], cb_x += xy_b[2 * i], cb_y += xy_b[2 * i + 1];
  }
  const double n = static_cast<double>(idx.size());
  ca_x /= n, ca_y /= n, cb_x /= n, cb_y /= n;
  double sxx = 0, sxy = 0, syy = 0, ux_x = 0, ux_y = 0, uy_x = 0, uy_y = 0;
  for (int i : idx) {
    const double x = xy_a[2 * i] - ca_x, y = xy_a[2 * i + 1] - ca_y;
    const double u = xy_b[2 * i] - cb_x, v = xy_b[2 * i + 1] - cb_y;
    sxx += x * x, sxy += x * y, syy += y * y;
    ux_x += u * x, ux_y += u * y, uy_x += v * x, uy_y += v * y;
  }
  const double det = sxx * syy - sxy * sxy;
  // Collinear (or coincident) points: the spread's smaller axis is below ~0.5 px.
  if (!(det > 0.25 * (sxx + syy) + 1e-9)) return false;
  const double a11 = (ux_x * syy - ux_y * sxy) / det, a12 = (ux_y * sxx - ux_x * sxy) / det;
  const double a21 = (uy_x * syy - uy_y * sxy) / det, a22 = (uy_y * sxx - uy_x * sxy) / det;
  *m = {a11, a12, cb_x - a11 * ca_x - a12 * ca_y, a21, a22, cb_y - a21 * ca_x - a22 * ca_y};
  return true;
}

// Where m sends the A point (x, y).
void Apply(const Affine& m, double x, double y, double* px, double* py) {
  *px = m[0] * x + m[1] * y + m[2];
  *py = m[3] * x + m[4] * y + m[5];
}

// The squared distance between where m sends match i's A point and its B point. Compared against the squared
// tolerance, which is exact: a float's square fits a double.
double SquaredResidual(const Affine& m, const std::vector<float>& xy_a, const std::vector<float>& xy_b, int i) {
  double px, py;
  Apply(m, xy_a[2 * i], xy_a[2 * i + 1], &px, &py);
  const double dx = px - xy_b[2 * i], dy = py - xy_b[2 * i + 1];
  return dx * dx + dy * dy;
}

// Matches bucketed by their A position in radius-sized squares, so a neighbour search looks at 3x3 buckets only.
class MatchGrid {
 public:
  MatchGrid(const std::vector<float>& xy_a, float radius) : xy_a_(xy_a), radius_(radius) {
    const int n = static_cast<int>(xy_a.size() / 2);
    for (int i = 0; i < n; ++i) {
      min_x_ = i == 0 ? xy_a[0] : std::min(min_x_, xy_a[2 * i]);
      min_y_ = i == 0 ? xy_a[1] : std::min(min_y_, xy_a[2 * i + 1]);
      max_x_ = i == 0 ? xy_a[0] : std::max(max_x_, xy_a[2 * i]);
      max_y_ = i == 0 ? xy_a[1] : std::max(max_y_, xy_a[2 * i + 1]);
    }
    w_ = static_cast<int>((max_x_ - min_x_) / radius) + 1;
    h_ = static_cast<int>((max_y_ - min_y_) / radius) + 1;
    buckets_.resize(static_cast<size_t>(w_) * h_);
    for (int i = 0; i < n; ++i) buckets_[Bucket(xy_a[2 * i], xy_a[2 * i + 1])].push_back(i);
  }

  // Up to k matches nearest to (x, y) within the radius, nearest first, `exclude` left out. `scratch` is the
  // caller's (one per thread), so one grid serves several threads.
  void Nearest(float x, float y, int k, int exclude, std::vector<int>* out,
               std::vector<std::pair<float, int>>* scratch) const {
    out->clear();
    std::vector<std::pair<float, int>>& near = *scratch;
    near.clear();
    const int bx = static_cast<int>(std::floor((x - min_x_) / radius_)),
              by = static_cast<int>(std::floor((y - min_y_) / radius_));
    for (int yy = std::max(0, by - 1); yy <= std::min(h_ - 1, by + 1); ++yy) {
      for (int xx = std::max(0, bx - 1); xx <= std::min(w_ - 1, bx + 1); ++xx) {
        for (int j : buckets_[static_cast<size_t>(yy) * w_ + xx]) {
          if (j == exclude) continue;
          const float dx = xy_a_[2 * j] - x, dy = xy_a_[2 * j + 1] - y;
          const float d2 = dx * dx + dy * dy;
          if (d2 <= radius_ * radius_) near.emplace_back(d2, j);
        }
      }
    }
    const size_t m = std::min(near.size(), static_cast<size_t>(k));
    std::partial_sort(near.begin(), near.begin() + m, near.end());
    for (size_t q = 0; q < m; ++q) out->push_back(near[q].second);
  }

 private:
  size_t Bucket(float x, float y) const {
    return static_cast<size_t>((y - min_y_) / radius_) * w_ + static_cast<size_t>((x - min_x_) / radius_);
  }
  const std::vector<float>& xy_a_;
  float radius_;
  float min_x_ = 0, min_y_ = 0, max_x_ = 0, max_y_ = 0;
  int w_ = 0, h_ = 0;
  std::vector<std::vector<int>> buckets_;
};

// The local affine map of the neighbouring matches: the seeded RANSAC's best hypothesis, refitted by least squares
// on its inliers; false when fewer than min_support neighbours agree.
bool FitLocalAffine(const std::vector<float>& xy_a, const std::vector<float>& xy_b, const std::vector<int>& neighbours,
                    const LocalConsistencyOptions& options, uint32_t seed, Affine* m) {
  const int k = static_cast<int>(neighbours.size());
  if (k < options.min_support) return false;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, k - 1);
  std::vector<int> sample(3), inliers, best_inliers;
  const double tolerance2 = static_cast<double>(options.max_residual) * options.max_residual;
  for (int h = 0; h < options.num_hypotheses; ++h) {
    sample[0] = pick(rng);
    do sample[1] = pick(rng);
    while (sample[1] == sample[0]);
    do sample[2] = pick(rng);
    while (sample[2] == sample[0] || sample[2] == sample[1]);
    for (int& s : sample) s = neighbours[s];
    if (!FitAffine(xy_a, xy_b, sample, m)) continue;
    inliers.clear();
    for (int j : neighbours) {
      if (SquaredResidual(*m, xy_a, xy_b, j) < tolerance2) inliers.push_back(j);
    }
    if (inliers.size() > best_inliers.size()) best_inliers.swap(inliers);
  }
  return static_cast<int>(best_inliers.size()) >= options.min_support && FitAffine(xy_a, xy_b, best_inliers, m);
}

}  // namespace

std::vector<bool> LocallyConsistentMatches(const std::vector<float>& xy_a, const std::vector<float>& xy_b,
                                           const LocalConsistencyOptions& options) {
  options.Check();
  if (xy_a.size() != xy_b.size() || xy_a.size() % 2 != 0) {
    throw std::invalid_argument("LocallyConsistentMatches: xy_a and xy_b must both be [N, 2]");
  }
  const int n = static_cast<int>(xy_a.size() / 2);
  std::vector<bool> keep(n, true);
  if (!options.enabled() || n == 0) return keep;
  const MatchGrid grid(xy_a, options.radius);
  const double tolerance2 = static_cast<double>(options.max_residual) * options.max_residual;
  std::vector<char> consistent(n, 0);  // not vector<bool>: threads write neighbouring items
  ParallelFor(n, options.num_threads, kMatchesPerChunk, [&](int64_t begin, int64_t end) {
    std::vector<int> neighbours;
    std::vector<std::pair<float, int>> scratch;
    Affine m;
    for (int i = static_cast<int>(begin); i < end; ++i) {
      grid.Nearest(xy_a[2 * i], xy_a[2 * i + 1], options.num_neighbours, i, &neighbours, &scratch);
      // Judged by the fit of its neighbours, never by a fit through itself.
      consistent[i] = FitLocalAffine(xy_a, xy_b, neighbours, options, options.seed + static_cast<uint32_t>(i), &m) &&
                      SquaredResidual(m, xy_a, xy_b, i) < tolerance2;
    }
  });
  for (int i = 0; i < n; ++i) keep[i] = consistent[i] != 0;
  return keep;
}

std::vector<GuidedMatch> GuidedMatches(const std::vector<float>& xy_a, const std::vector<float>& xy_b,
                                       const std::vector<std::pair<int, int>>& matches, const float* descriptors_a,
                                       const float* descriptors_b, int dim, const LocalConsistencyOptions& options,
                                       float min_similarity) {
  options.Check();
  if (xy_a.size() % 2 != 0 || xy_b.size() % 2 != 0 || dim <= 0) {
    throw std::invalid_argument("GuidedMatches: keypoints must be [N, 2] and dim > 0");
  }
  const int na = static_cast<int>(xy_a.size() / 2), nb = static_cast<int>(xy_b.size() / 2);
  std::vector<GuidedMatch> out;
  if (!options.enabled() || matches.empty()) return out;
  std::vector<bool> used_a(na, false), used_b(nb, false);
  std::vector<float> match_a, match_b;  // [M, 2] positions of the given matches
  for (const auto& [ia, ib] : matches) {
    if (ia < 0 || ia >= na || ib < 0 || ib >= nb)
      throw std::invalid_argument("GuidedMatches: match index out of range");
    used_a[ia] = used_b[ib] = true;
    match_a.insert(match_a.end(), {xy_a[2 * ia], xy_a[2 * ia + 1]});
    match_b.insert(match_b.end(), {xy_b[2 * ib], xy_b[2 * ib + 1]});
  }
  const MatchGrid by_a(match_a, options.radius);
  // B keypoints bucketed at the tolerance, for the candidates around a prediction.
  const float cell = std::max(options.max_residual, 1.0f);
  std::unordered_map<int64_t, std::vector<int>> b_cells;
  auto key = [](int cx, int cy) { return (static_cast<int64_t>(cy) << 32) ^ static_cast<uint32_t>(cx); };
  for (int j = 0; j < nb; ++j) {
    if (used_b[j]) continue;
    b_cells[key(static_cast<int>(std::floor(xy_b[2 * j] / cell)), static_cast<int>(std::floor(xy_b[2 * j + 1] / cell)))]
        .push_back(j);
  }
  const double tol2 = static_cast<double>(options.max_residual) * options.max_residual;
  std::vector<int> proposed_b(na, -1);  // per A keypoint: its proposal's B keypoint (-1: none) and similarity
  std::vector<float> proposed_similarity(na, 0);
  ParallelFor(na, options.num_threads, kMatchesPerChunk, [&](int64_t begin, int64_t end) {
    std::vector<int> neighbours;
    std::vector<std::pair<float, int>> scratch;
    Affine m;
    for (int i = static_cast<int>(begin); i < end; ++i) {
      if (used_a[i]) continue;
      by_a.Nearest(xy_a[2 * i], xy_a[2 * i + 1], options.num_neighbours, -1, &neighbours, &scratch);
      if (!FitLocalAffine(match_a, match_b, neighbours, options, options.seed + static_cast<uint32_t>(i), &m)) continue;
      double px, py;
      Apply(m, xy_a[2 * i], xy_a[2 * i + 1], &px, &py);
      const int cx = static_cast<int>(std::floor(px / cell)), cy = static_cast<int>(std::floor(py / cell));
      int best = -1;
      float best_sim = min_similarity;
      for (int yy = cy - 1; yy <= cy + 1; ++yy) {
        for (int xx = cx - 1; xx <= cx + 1; ++xx) {
          const auto it = b_cells.find(key(xx, yy));
          if (it == b_cells.end()) continue;
          for (int j : it->second) {
            const double dx = xy_b[2 * j] - px, dy = xy_b[2 * j + 1] - py;
            if (dx * dx + dy * dy >= tol2) continue;
            float sim = 0;
            const float* da = descriptors_a + static_cast<size_t>(i) * dim;
            const float* db = descriptors_b + static_cast<size_t>(j) * dim;
            for (int d = 0; d < dim; ++d) sim += da[d] * db[d];
            if (sim > best_sim) {
              best_sim = sim;
              best = j;
            }
          }
        }
      }
      proposed_b[i] = best;
      proposed_similarity[i] = best_sim;
    }
  });
  std::vector<GuidedMatch> proposals;
  for (int i = 0; i < na; ++i) {
    if (proposed_b[i] >= 0) proposals.push_back({i, proposed_b[i], proposed_similarity[i]});
  }
  // One-to-one: the most similar proposal of a B keypoint wins.
  std::stable_sort(proposals.begin(), proposals.end(),
                   [](const GuidedMatch& x, const GuidedMatch& y) { return x.similarity > y.similarity; });
  for (const GuidedMatch& p : proposals) {
    if (used_b[p.idx_b]) continue;
    used_b[p.idx_b] = true;
    out.push_back(p);
  }
  std::sort(out.begin(), out.end(), [](const GuidedMatch& x, const GuidedMatch& y) { return x.idx_a < y.idx_a; });
  return out;
}

}  // namespace superncn
