#include "matcher/conv4d.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

void ExpectMatchesReference(int cin, int cout, int k, std::vector<int64_t> spatial, int64_t chunk_elements,
                            bool training_path = false) {
  torch::manual_seed(k * 10 + cin);
  Conv4d conv(cin, cout, k, chunk_elements);
  std::vector<int64_t> shape = {2, cin};
  shape.insert(shape.end(), spatial.begin(), spatial.end());
  const auto x = torch::randn(shape);
  // With autograd on (training) the conv3d path runs, under NoGradGuard the GEMM path.
  torch::Tensor fast;
  if (training_path) {
    fast = conv->forward(x).detach();
  } else {
    torch::NoGradGuard no_grad;
    fast = conv->forward(x);
  }
  torch::NoGradGuard no_grad;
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

TEST(Conv4d, GemmPathCoversBothChannelOrdersAndChunking) {
  ExpectMatchesReference(3, 2, 3, {5, 4, 3, 6}, 64 << 20);  // Cin > Cout: channels first, then shifted sums
  ExpectMatchesReference(4, 1, 3, {6, 3, 4, 5}, 1);         // ... one hA row per chunk
  ExpectMatchesReference(1, 4, 3, {6, 3, 4, 5}, 1);         // Cin <= Cout: im2col, one row per chunk
  ExpectMatchesReference(3, 1, 5, {5, 6, 3, 4}, 2000);      // k = 5 with halo rows
}

TEST(Conv4d, TrainingPathMatchesTheReferenceToo) {
  ExpectMatchesReference(1, 3, 3, {4, 5, 3, 6}, 64 << 20, true);
  ExpectMatchesReference(3, 1, 3, {5, 3, 4, 4}, 1, true);
}

TEST(Conv4d, RejectsEvenKernelsAndWrongChannels) {
  EXPECT_THROW(Conv4d(1, 1, 4), std::invalid_argument);
  Conv4d conv(2, 1, 3);
  EXPECT_THROW(conv->forward(torch::zeros({1, 1, 3, 3, 3, 3})), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
