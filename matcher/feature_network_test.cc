#include "matcher/feature_network.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

TEST(FeatureNetwork, OutputShapesAndNormalisation) {
  torch::manual_seed(1);
  FeatureNetwork net(FeatureNetworkOptions{});
  const auto out = net->forward(torch::rand({2, 1, 64, 96}));
  EXPECT_EQ(out.keypoint_logits.sizes(), (std::vector<int64_t>{2, 65, 8, 12}));
  EXPECT_EQ(out.features_8.sizes(), (std::vector<int64_t>{2, 128, 8, 12}));
  EXPECT_EQ(out.descriptors.sizes(), (std::vector<int64_t>{2, 256, 4, 6}));
  EXPECT_TRUE(torch::allclose(out.descriptors.norm(2, 1), torch::ones({2, 4, 6}), 1e-4, 1e-5));
  const auto prob = KeypointLogitsToProbability(out.keypoint_logits);
  EXPECT_EQ(prob.sizes(), (std::vector<int64_t>{2, 1, 64, 96}));
  // Each 8x8 cell's probabilities plus the dropped dustbin sum to 1.
  const auto cell_sums = prob.view({2, 8, 8, 12, 8}).sum({2, 4});
  EXPECT_LT(cell_sums.max().item<float>(), 1.0f + 1e-5f);
}

TEST(FeatureNetwork, PixelShuffleOrderMatchesTheCellLayout) {
  // Logit channel c of cell (0, 0) must land at pixel (c / 8, c % 8).
  auto logits = torch::full({1, 65, 1, 1}, -20.0);
  logits[0][8 * 3 + 5][0][0] = 20.0;
  const auto prob = KeypointLogitsToProbability(logits).view({8, 8});
  EXPECT_GT(prob[3][5].item<float>(), 0.99f);
}

TEST(FeatureNetwork, RejectsBadShapes) {
  FeatureNetwork net(FeatureNetworkOptions{});
  EXPECT_THROW(net->forward(torch::rand({1, 3, 64, 64})), std::invalid_argument);
  EXPECT_THROW(net->forward(torch::rand({1, 1, 60, 64})), std::invalid_argument);
  FeatureNetworkOptions bad;
  bad.stem_channels = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
