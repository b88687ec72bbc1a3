#include "matcher/similarity.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace superncn {
namespace {

// The convolution gives the matrix product's numbers, for a map's columns (row-major over h, w) and for a list's.
TEST(Similarities, AreTheDotProductsOfEveryRowWithEveryColumn) {
  torch::manual_seed(5);
  const torch::Tensor rows = torch::randn({7, 16});
  const torch::Tensor map = torch::randn({1, 16, 3, 5});
  const torch::Tensor expected = rows.mm(map.view({16, 15}));
  const torch::Tensor s = Similarities(rows, map);
  ASSERT_EQ(s.sizes(), (std::vector<int64_t>{7, 15}));
  EXPECT_TRUE(torch::allclose(s, expected, 1e-4, 1e-5));
  const torch::Tensor list = torch::randn({9, 16});
  const torch::Tensor columns = AsColumns(list);
  ASSERT_EQ(columns.sizes(), (std::vector<int64_t>{1, 16, 9, 1}));
  EXPECT_TRUE(torch::allclose(Similarities(rows, columns), rows.mm(list.t()), 1e-4, 1e-5));
  EXPECT_THROW(Similarities(rows, torch::randn({1, 8, 3, 5})), std::invalid_argument);
  EXPECT_THROW(AsColumns(torch::randn({2, 3, 4})), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
