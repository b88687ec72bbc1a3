#include "matcher/neighbourhood_consensus.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

torch::Tensor Swap(const torch::Tensor& x) { return x.permute({0, 1, 4, 5, 2, 3}).contiguous(); }

torch::Tensor RandomDescriptors(int h, int w, int seed) {
  torch::manual_seed(seed);
  return torch::nn::functional::normalize(torch::randn({1, 16, h, w}),
                                          torch::nn::functional::NormalizeFuncOptions().dim(1));
}

TEST(NeighbourhoodConsensus, CorrelationIsTheDotProductOfCells) {
  const auto a = RandomDescriptors(3, 4, 1), b = RandomDescriptors(2, 5, 2);
  const auto c = FeatureCorrelation(a, b);
  EXPECT_EQ(c.sizes(), (std::vector<int64_t>{1, 1, 3, 4, 2, 5}));
  const float expected = (a.select(2, 1).select(2, 2) * b.select(2, 1).select(2, 3)).sum().item<float>();
  EXPECT_NEAR(c[0][0][1][2][1][3].item<float>(), expected, 1e-5);
}

TEST(NeighbourhoodConsensus, MutualMatchingKeepsMutualMaximaAndShrinksTheRest) {
  const auto c = torch::rand({1, 1, 3, 3, 4, 2});
  const auto m = MutualMatching(c);
  EXPECT_TRUE((m <= c + 1e-6).all().item<bool>());
  // The global maximum is the maximum of its row and column: it stays (almost) unchanged.
  const auto idx = c.argmax().item<int64_t>();
  EXPECT_NEAR(m.view(-1)[idx].item<float>(), c.view(-1)[idx].item<float>(), 1e-4);
}

TEST(NeighbourhoodConsensus, SymmetricModeIsIndependentOfImageOrder) {
  torch::manual_seed(3);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  torch::NoGradGuard no_grad;
  const auto a = RandomDescriptors(4, 5, 4), b = RandomDescriptors(5, 3, 5);
  const auto ab = ConsensusCorrelation(nc, a, b);
  const auto ba = ConsensusCorrelation(nc, b, a);
  EXPECT_LT((Swap(ab) - ba).abs().max().item<float>(), 1e-5f);
  const auto m_ab = MutualCellMatches(ab, 0), m_ba = MutualCellMatches(ba, 0);
  ASSERT_EQ(m_ab.size(), m_ba.size());
  for (const auto& m : m_ab) {
    const bool found = std::any_of(m_ba.begin(), m_ba.end(), [&](const CellMatch& r) {
      return r.a_row == m.b_row && r.a_col == m.b_col && r.b_row == m.a_row && r.b_col == m.a_col;
    });
    EXPECT_TRUE(found);
  }
}

TEST(NeighbourhoodConsensus, IdenticalMapsMatchEveryCellToItself) {
  torch::manual_seed(7);
  NeighbourhoodConsensus nc(NeighbourhoodConsensusOptions{});
  torch::NoGradGuard no_grad;
  const auto a = RandomDescriptors(4, 6, 8);
  // Without trained weights NC could blur the peaks; the raw mutual filter alone must be exact.
  const auto matches = MutualCellMatches(MutualMatching(FeatureCorrelation(a, a)), 0);
  ASSERT_EQ(matches.size(), 24u);
  for (const auto& m : matches) {
    EXPECT_EQ(m.a_row, m.b_row);
    EXPECT_EQ(m.a_col, m.b_col);
  }
  const auto score = MatchScore(ConsensusCorrelation(nc, a, a));
  EXPECT_GT(score.item<float>(), 0);
  EXPECT_LE(score.item<float>(), 1);
}

TEST(NeighbourhoodConsensus, OptionsAreChecked) {
  NeighbourhoodConsensusOptions o;
  o.channels = {16, 2};
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.channels = {16};
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
