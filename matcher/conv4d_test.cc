#include "matcher/conv4d.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

void ExpectMatchesReference(int cin, int cout, int k, std::vector<int64_t> spatial, int64_t chunk_elements) {
  torch::manual_seed(k * 10 + cin);
  Conv4d conv(cin, cout, k, chunk_elements);
  std::vector<int64_t> shape = {2, cin};
  shape.insert(shape.end(), spatial.begin(), spatial.end());
  const auto x = torch::randn(shape);
  torch::NoGradGuard no_grad;
  const auto fast = conv->forward(x);
  const auto ref = Conv4dReference(x, conv->weight, conv->bias);
  ASSERT_EQ(fast.sizes(), ref.sizes());
  EXPECT_LT((fast - ref).abs().max().item<float>(), 1e-4f) << "k=" << k << " cin=" << cin << " cout=" << cout;
}

TEST(Conv4d, MatchesTheNaiveReferenceOnNonSquareMaps) {
  ExpectMatchesReference(1, 3, 3, {4, 5, 3, 6}, 64 << 20);
  ExpectMatchesReference(2, 2, 3, {5, 3, 4, 4}, 64 << 20);
  ExpectMatchesReference(2, 1, 5, {6, 4, 5, 3}, 64 << 20);
}

TEST(Conv4d, ChunkingDoesNotChangeTheResult) {
  ExpectMatchesReference(2, 3, 3, {7, 4, 3, 5}, 1);    // one hA row per chunk
  ExpectMatchesReference(1, 2, 5, {6, 3, 4, 4}, 300);  // a few rows per chunk
}

TEST(Conv4d, RejectsEvenKernelsAndWrongChannels) {
  EXPECT_THROW(Conv4d(1, 1, 4), std::invalid_argument);
  Conv4d conv(2, 1, 3);
  EXPECT_THROW(conv->forward(torch::zeros({1, 1, 3, 3, 3, 3})), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
