#include "matcher/sparse_consensus.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <set>

namespace superncn {
namespace {

torch::Tensor RandomDescriptors(int h, int w, int seed, int channels = 16) {
  torch::manual_seed(seed);
  return torch::nn::functional::normalize(torch::randn({1, channels, h, w}),
                                          torch::nn::functional::NormalizeFuncOptions().dim(1));
}

// Every site of an hA x wA x hB x wB volume, with random values.
SparseVolume FullVolume(int64_t hA, int64_t wA, int64_t hB, int64_t wB, int64_t channels, int seed) {
  torch::manual_seed(seed);
  SparseVolume v;
  v.hA = hA, v.wA = wA, v.hB = hB, v.wB = wB;
  const torch::Tensor keys = torch::arange(v.cells_a() * v.cells_b());
  v.a = keys.div(v.cells_b(), "floor");
  v.b = keys.remainder(v.cells_b());
  v.values = torch::randn({keys.size(0), channels});
  return v;
}

// The sites of `v` where `keep` is true.
SparseVolume Subset(const SparseVolume& v, const torch::Tensor& keep) {
  SparseVolume s = v;
  s.a = v.a.masked_select(keep);
  s.b = v.b.masked_select(keep);
  s.values = v.values.index_select(0, keep.nonzero().squeeze(1));
  return s;
}

// The dense [1, C, hA, wA, hB, wB] volume read at the sites of `v`: [S, C].
torch::Tensor AtSites(const torch::Tensor& dense, const SparseVolume& v) {
  const int64_t C = dense.size(1);
  return dense.reshape({C, v.cells_a() * v.cells_b()}).index_select(1, v.a * v.cells_b() + v.b).t();
}

TEST(SparseConsensus, KnnUnionIsTheBruteForceUnionOfBothDirections) {
  const auto dA = RandomDescriptors(3, 5, 1), dB = RandomDescriptors(4, 3, 2);
  const torch::Tensor dense = FeatureCorrelation(dA, dB).reshape({15, 12});
  for (const int64_t block_rows : {int64_t{1}, int64_t{4}, int64_t{1024}}) {  // the running top-k across blocks
    SparseConsensusOptions o;
    o.num_neighbours = 3;
    o.block_rows = block_rows;
    const SparseVolume v = KnnCorrelation(dA, dB, o);
    std::set<std::pair<int64_t, int64_t>> expected;
    const auto rows = std::get<1>(dense.topk(3, 1)), columns = std::get<1>(dense.topk(3, 0));
    for (int64_t a = 0; a < 15; ++a)
      for (int64_t j = 0; j < 3; ++j) expected.insert({a, rows[a][j].item<int64_t>()});
    for (int64_t b = 0; b < 12; ++b)
      for (int64_t j = 0; j < 3; ++j) expected.insert({columns[j][b].item<int64_t>(), b});
    ASSERT_EQ(v.size(), static_cast<int64_t>(expected.size())) << "block_rows " << block_rows;
    auto it = expected.begin();
    for (int64_t s = 0; s < v.size(); ++s, ++it) {  // sorted by (a, b), as the set
      EXPECT_EQ(v.a[s].item<int64_t>(), it->first);
      EXPECT_EQ(v.b[s].item<int64_t>(), it->second);
      EXPECT_NEAR(v.values[s][0].item<float>(), dense[it->first][it->second].item<float>(), 1e-6);
    }
  }
}

TEST(SparseConsensus, NeighbourTableAtEdgeAndInactiveCells) {
  const SparseVolume full = FullVolume(2, 3, 2, 2, 1, 3);
  const torch::Tensor table = SubmanifoldNeighbours(full, 3);
  ASSERT_EQ(table.sizes(), (std::vector<int64_t>{24, 81}));
  const int64_t S = full.size();
  // Site 0 is the corner (0,0,0,0): of its 81 offsets only those with every step in {0, +1} lie inside.
  EXPECT_EQ((table[0] != S).sum().item<int64_t>(), 16);
  EXPECT_EQ(table[0][40].item<int64_t>(), 0);  // the centre offset is the site itself
  // Offset (0, 0, 0, +1) of site 0 is (0,0,0,1) = site 1; offset (+1, 0, 0, 0) is cell a = 3 (row 1), site 3 * 4.
  EXPECT_EQ(table[0][40 + 1].item<int64_t>(), 1);
  EXPECT_EQ(table[0][40 + 27].item<int64_t>(), 12);
  // Without site 1, its slot reads the zero row and the others move down one index.
  torch::Tensor keep = torch::ones({S}, torch::kBool);
  keep[1] = false;
  const torch::Tensor sparse = SubmanifoldNeighbours(Subset(full, keep), 3);
  EXPECT_EQ(sparse[0][41].item<int64_t>(), S - 1);
  EXPECT_EQ(sparse[0][40 + 27].item<int64_t>(), 11);
  EXPECT_EQ((sparse[0] != S - 1).sum().item<int64_t>(), 15);
}

TEST(SparseConsensus, SparseConvOfAFullVolumeIsTheDenseConv) {
  for (const auto& [cin, cout] : {std::make_pair(1, 16), std::make_pair(16, 1), std::make_pair(2, 3)}) {
    torch::manual_seed(cin * 7 + cout);
    Conv4d conv(cin, cout, 3);
    const SparseVolume v = FullVolume(3, 4, 4, 3, cin, cin + cout);
    torch::NoGradGuard no_grad;
    const torch::Tensor dense = conv->forward(ToDense(v));
    const torch::Tensor sparse = SparseConv4d(v.values, SubmanifoldNeighbours(v, 3), conv->weight, conv->bias, 7);
    EXPECT_LT((sparse - AtSites(dense, v)).abs().max().item<float>(), 1e-4f) << cin << " -> " << cout;
  }
}

TEST(SparseConsensus, SparseConvIsTheDenseConvOfTheZeroFilledVolumeAtActiveSites) {
  torch::manual_seed(11);
  Conv4d conv(2, 4, 3);
  const SparseVolume full = FullVolume(4, 3, 3, 5, 2, 12);
  const SparseVolume v = Subset(full, torch::rand({full.size()}) < 0.3);
  ASSERT_GT(v.size(), 10);
  torch::NoGradGuard no_grad;
  const torch::Tensor reference = Conv4dReference(ToDense(v), conv->weight, conv->bias);
  const torch::Tensor sparse = SparseConv4d(v.values, SubmanifoldNeighbours(v, 3), conv->weight, conv->bias, 1 << 14);
  EXPECT_LT((sparse - AtSites(reference, v)).abs().max().item<float>(), 1e-4f);
}

// The table against a lookup in a map of the active sites, for both kernel sizes NC uses, on an uneven volume.
TEST(SparseConsensus, NeighbourTableIsTheMapLookup) {
  const SparseVolume full = FullVolume(4, 5, 3, 6, 1, 21);
  torch::manual_seed(22);
  const SparseVolume v = Subset(full, torch::rand({full.size()}) < 0.4);
  std::map<std::array<int64_t, 4>, int64_t> index;
  for (int64_t s = 0; s < v.size(); ++s) {
    const int64_t a = v.a[s].item<int64_t>(), b = v.b[s].item<int64_t>();
    index[{a / v.wA, a % v.wA, b / v.wB, b % v.wB}] = s;
  }
  for (const int k : {3, 5}) {
    const torch::Tensor table = SubmanifoldNeighbours(v, k);
    const int p = k / 2;
    for (int64_t s = 0; s < v.size(); ++s) {
      const int64_t a = v.a[s].item<int64_t>(), b = v.b[s].item<int64_t>();
      int64_t tap = 0;
      for (int d0 = -p; d0 <= p; ++d0)
        for (int d1 = -p; d1 <= p; ++d1)
          for (int d2 = -p; d2 <= p; ++d2)
            for (int d3 = -p; d3 <= p; ++d3, ++tap) {
              const auto it = index.find({a / v.wA + d0, a % v.wA + d1, b / v.wB + d2, b % v.wB + d3});
              ASSERT_EQ(table[s][tap].item<int64_t>(), it == index.end() ? v.size() : it->second)
                  << "kernel " << k << ", site " << s << ", tap " << tap;
            }
    }
  }
}

// Inference's gather loop and the differentiable gather give the same numbers.
TEST(SparseConsensus, InferenceAndTrainingConvolutionsAgree) {
  torch::manual_seed(31);
  Conv4d conv(8, 2, 3);
  const SparseVolume full = FullVolume(4, 4, 5, 3, 8, 32);
  const SparseVolume v = Subset(full, torch::rand({full.size()}) < 0.3);
  const torch::Tensor table = SubmanifoldNeighbours(v, 3);
  const torch::Tensor training = SparseConv4d(v.values, table, conv->weight, conv->bias, 50);  // weights need grad
  ASSERT_TRUE(training.requires_grad());
  // The whole symmetric stack too (its second layer is block-diagonal over the two stacks' channels).
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  const SparseVolume knn =
      KnnCorrelation(RandomDescriptors(5, 6, 33), RandomDescriptors(6, 4, 34), SparseConsensusOptions{});
  const torch::Tensor trained = SparseConsensus(nc, knn, 64).values;
  ASSERT_TRUE(trained.requires_grad());
  torch::NoGradGuard no_grad;
  const torch::Tensor inference = SparseConv4d(v.values, table, conv->weight, conv->bias, 50);
  EXPECT_LT((inference - training.detach()).abs().max().item<float>(), 1e-5f);
  EXPECT_LT((SparseConsensus(nc, knn, 64).values - trained.detach()).abs().max().item<float>(), 1e-5f);
}

TEST(SparseConsensus, WithEveryCellAsNeighbourItIsTheDensePath) {
  torch::manual_seed(5);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  torch::NoGradGuard no_grad;
  const auto dA = RandomDescriptors(4, 5, 6), dB = RandomDescriptors(3, 6, 7);
  SparseConsensusOptions o;
  o.num_neighbours = 20;  // >= both images' cells: every site is active
  const SparseVolume v = SparseConsensus(nc, KnnCorrelation(dA, dB, o), 100);
  ASSERT_EQ(v.size(), 20 * 18);
  const torch::Tensor dense = ConsensusCorrelation(nc, dA, dB);
  EXPECT_LT((ToDense(v) - dense).abs().max().item<float>(), 1e-4f);
  const auto sparse_matches = SparseMutualCellMatches(v, 0), dense_matches = MutualCellMatches(dense, 0);
  ASSERT_EQ(sparse_matches.size(), dense_matches.size());
  for (size_t i = 0; i < dense_matches.size(); ++i) {
    EXPECT_EQ(sparse_matches[i].a_row * 100 + sparse_matches[i].a_col,
              dense_matches[i].a_row * 100 + dense_matches[i].a_col);
    EXPECT_EQ(sparse_matches[i].b_row * 100 + sparse_matches[i].b_col,
              dense_matches[i].b_row * 100 + dense_matches[i].b_col);
    EXPECT_NEAR(sparse_matches[i].score, dense_matches[i].score, 1e-5);
  }
}

TEST(SparseConsensus, MutualFilterOfTheKnnVolumeEqualsTheDenseFilterAtItsSites) {
  const auto dA = RandomDescriptors(5, 4, 8), dB = RandomDescriptors(4, 6, 9);
  SparseConsensusOptions o;
  o.num_neighbours = 2;
  const SparseVolume v = KnnCorrelation(dA, dB, o);
  const torch::Tensor dense = MutualMatching(FeatureCorrelation(dA, dB));
  EXPECT_LT((SparseMutualMatching(v) - AtSites(dense, v)).abs().max().item<float>(), 1e-5f);
}

TEST(SparseConsensus, CellMatchesDoNotDependOnImageOrder) {
  torch::manual_seed(13);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  torch::NoGradGuard no_grad;
  const auto dA = RandomDescriptors(6, 7, 14), dB = RandomDescriptors(5, 8, 15);
  const SparseConsensusOptions o;
  const auto ab = SparseMutualCellMatches(SparseConsensus(nc, KnnCorrelation(dA, dB, o), 1 << 14), 0);
  const auto ba = SparseMutualCellMatches(SparseConsensus(nc, KnnCorrelation(dB, dA, o), 1 << 14), 0);
  ASSERT_FALSE(ab.empty());
  ASSERT_EQ(ab.size(), ba.size());
  for (const CellMatch& m : ab) {
    EXPECT_TRUE(std::any_of(ba.begin(), ba.end(), [&](const CellMatch& r) {
      return r.a_row == m.b_row && r.a_col == m.b_col && r.b_row == m.a_row && r.b_col == m.a_col;
    }));
  }
}

TEST(SparseConsensus, IdenticalMapsMatchEveryCellToItself) {
  const auto d = RandomDescriptors(5, 6, 16);
  const SparseConsensusOptions o;
  SparseVolume v = KnnCorrelation(d, d, o);
  v.values = SparseMutualMatching(v);
  const auto matches = SparseMutualCellMatches(v, 0);
  ASSERT_EQ(matches.size(), 30u);
  for (const CellMatch& m : matches) {
    EXPECT_EQ(m.a_row, m.b_row);
    EXPECT_EQ(m.a_col, m.b_col);
  }
}

TEST(SparseConsensus, MatchScoreIsTheDenseScoreOfTheZeroFilledVolume) {
  torch::manual_seed(25);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  const auto dA = RandomDescriptors(4, 5, 26), dB = RandomDescriptors(5, 4, 27);
  SparseConsensusOptions o;
  o.num_neighbours = 3;
  const SparseVolume v = SparseConsensus(nc, KnnCorrelation(dA, dB, o), 1 << 14);
  EXPECT_NEAR(SparseMatchScore(v).item<float>(), MatchScore(ToDense(v))[0].item<float>(), 1e-6);
  SparseMatchScore(v).backward();  // the sparse-mode stage-2 loss trains the weights
  EXPECT_GT(nc->layers()[1]->weight.grad().abs().sum().item<float>(), 0);
}

TEST(SparseConsensus, GradientsReachTheWeights) {
  torch::manual_seed(17);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  const auto dA = RandomDescriptors(4, 4, 18).requires_grad_(), dB = RandomDescriptors(4, 5, 19);
  const SparseVolume v = SparseConsensus(nc, KnnCorrelation(dA, dB, SparseConsensusOptions{}), 1 << 14);
  v.values.sum().backward();
  EXPECT_GT(nc->layers()[0]->weight.grad().abs().sum().item<float>(), 0);
  EXPECT_GT(dA.grad().abs().sum().item<float>(), 0);
}

TEST(SparseConsensus, OptionsAndShapesAreChecked) {
  SparseConsensusOptions o;
  o.num_neighbours = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = SparseConsensusOptions{};
  o.block_rows = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_THROW(KnnCorrelation(torch::zeros({2, 4, 3, 3}), torch::zeros({2, 4, 3, 3}), SparseConsensusOptions{}),
               std::invalid_argument);
  EXPECT_THROW(KnnCorrelation(torch::zeros({1, 4, 3, 3}), torch::zeros({1, 5, 3, 3}), SparseConsensusOptions{}),
               std::invalid_argument);
  EXPECT_THROW(SubmanifoldNeighbours(FullVolume(1, 1, 1, 1, 1, 0), 2), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
