#include "matcher/merge.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace superncn {
namespace {

TEST(Merge, RecoversAKnownShiftWithinMatchedCells) {
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0, 1);
  const int cells_h = 3, cells_w = 4, dim = 8;
  CellKeypoints a, b;
  for (CellKeypoints* k : {&a, &b}) {
    k->cells_h = cells_h;
    k->cells_w = cells_w;
    k->dim = dim;
    k->by_cell.resize(cells_h * cells_w);
  }
  std::vector<std::vector<float>> descs;
  for (int cell = 0; cell < cells_h * cells_w; ++cell) {
    for (int q = 0; q < 4; ++q) {
      std::vector<float> d(dim);
      float norm = 0;
      for (float& v : d) {
        v = n(rng);
        norm += v * v;
      }
      for (float& v : d) v /= std::sqrt(norm);
      const int r = cell / cells_w, c = cell % cells_w;
      a.by_cell[cell].push_back(a.size());
      a.xy.insert(a.xy.end(), {c * 16.f + (q % 2) * 8 + 2, r * 16.f + (q / 2) * 8 + 3});
      a.score.push_back(1);
      a.cell.push_back(cell);
      a.descriptors.insert(a.descriptors.end(), d.begin(), d.end());
      if (c + 1 < cells_w) {
        const int bcell = r * cells_w + c + 1;
        b.by_cell[bcell].push_back(b.size());
        b.xy.insert(b.xy.end(), {a.xy[a.xy.size() - 2] + 16, a.xy.back()});
        b.score.push_back(1);
        b.cell.push_back(bcell);
        b.descriptors.insert(b.descriptors.end(), d.begin(), d.end());
      }
    }
  }
  std::vector<CellMatch> cells;
  for (int r = 0; r < cells_h; ++r) {
    for (int c = 0; c + 1 < cells_w; ++c) cells.push_back({r, c, r, c + 1, 0.9f});
  }
  for (int radius : {0, 1}) {
    const auto matches = MergeCellMatches(cells, a, b, MergeOptions{radius, 0.0f});
    EXPECT_EQ(matches.size(), 36u);
    for (const auto& m : matches) {
      EXPECT_FLOAT_EQ(b.xy[2 * m.idx_b] - a.xy[2 * m.idx_a], 16.0f);
      EXPECT_FLOAT_EQ(b.xy[2 * m.idx_b + 1], a.xy[2 * m.idx_a + 1]);
    }
  }
}

// A keypoint whose true match was not detected in B still has a mutual nearest neighbour there (the least
// unlike candidate); the ratio test drops it and keeps the distinctive match.
TEST(Merge, RatioTestDropsAMutualMatchWithoutADistinctiveCandidate) {
  auto unit = [](std::vector<float> v) {
    float n = 0;
    for (float x : v) n += x * x;
    for (float& x : v) x /= std::sqrt(n);
    return v;
  };
  const std::vector<float> e1 = {1, 0, 0, 0}, e2 = {0, 1, 0, 0};
  CellKeypoints a, b;
  for (CellKeypoints* k : {&a, &b}) {
    k->cells_h = k->cells_w = 1;
    k->dim = 4;
    k->by_cell.resize(1);
  }
  auto add = [](CellKeypoints* k, const std::vector<float>& d) {
    k->by_cell[0].push_back(k->size());
    k->xy.insert(k->xy.end(), {4.f * k->size(), 4});
    k->score.push_back(1);
    k->cell.push_back(0);
    k->descriptors.insert(k->descriptors.end(), d.begin(), d.end());
  };
  add(&a, e1);
  add(&a, e2);
  add(&b, e1);                      // a0's true match
  add(&b, unit({0, 0.30f, 1, 0}));  // a1's best, by a hair
  add(&b, unit({0, 0.28f, 0, 1}));
  const std::vector<CellMatch> cells = {{0, 0, 0, 0, 1.0f}};
  MergeOptions mutual_only;
  EXPECT_EQ(MergeCellMatches(cells, a, b, mutual_only).size(), 2u);
  MergeOptions ratio;
  ratio.max_ratio = 0.9f;
  const auto kept = MergeCellMatches(cells, a, b, ratio);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].idx_a, 0u);
  EXPECT_EQ(kept[0].idx_b, 0u);
  ratio.max_ratio = 0.0f;
  EXPECT_THROW(ratio.Check(), std::invalid_argument);
}

TEST(Merge, UsesEachKeypointOncePerPair) {
  CellKeypoints a = CellCentreKeypoints(2, 2), b = CellCentreKeypoints(2, 2);
  a.dim = b.dim = 1;
  a.descriptors.assign(4, 1.0f);
  b.descriptors.assign(4, 1.0f);
  // Two cells of A claim the same cell of B.
  const auto matches = MergeCellMatches({{0, 0, 1, 1, 0.9f}, {0, 1, 1, 1, 0.5f}}, a, b, MergeOptions{});
  ASSERT_EQ(matches.size(), 1u);
  EXPECT_EQ(matches[0].idx_a, 0u);
}

}  // namespace
}  // namespace superncn
