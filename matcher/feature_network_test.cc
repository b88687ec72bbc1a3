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

// A random network with BatchNorm, in inference mode.
FeatureNetwork EvalNetwork(int seed) {
  torch::manual_seed(seed);
  FeatureNetworkOptions options;
  options.batch_norm = true;
  FeatureNetwork net(options);
  net->eval();
  return net;
}

TEST(FeatureNetwork, KeypointLogitsAloneEqualTheFullPass) {
  FeatureNetwork net = EvalNetwork(2);
  const auto image = torch::rand({1, 1, 48, 64});
  EXPECT_TRUE(torch::equal(net->keypoint_logits(image), net->forward(image).keypoint_logits));
  EXPECT_THROW(net->keypoint_logits(torch::rand({1, 1, 40, 64})), std::invalid_argument);
}

TEST(FeatureNetwork, DenseFeaturesOfTheFullPassEqualTheirOwnPass) {
  FeatureNetwork net = EvalNetwork(3);
  const auto image = torch::rand({1, 1, 48, 64});
  EXPECT_FALSE(net->forward(image).dense.defined());
  for (const int stride : {1, 2, 4, 8}) {
    const FeatureNetworkOutput out = net->forward(image, stride);
    EXPECT_TRUE(torch::equal(out.dense, net->dense_features(image, stride))) << "stride " << stride;
    EXPECT_TRUE(torch::equal(out.descriptors, net->forward(image).descriptors)) << "stride " << stride;
  }
  EXPECT_THROW(net->forward(image, 3), std::invalid_argument);
}

// With a keypoint branch the keypoint logits come from it, every path alike; the descriptors do not read it.
TEST(FeatureNetwork, AKeypointBranchFeedsTheKeypointDecoderOnEveryPath) {
  FeatureNetworkOptions options;
  options.batch_norm = true;
  options.keypoint_branch = true;
  torch::manual_seed(5);
  FeatureNetwork net(options);
  net->eval();
  torch::NoGradGuard no_grad;
  const auto image = torch::rand({1, 1, 48, 64});
  const FeatureNetworkOutput out = net->forward(image, 2);
  const torch::Tensor pooled = torch::max_pool2d(net->dense_features(image, 2), 2);
  EXPECT_TRUE(torch::allclose(out.keypoint_logits, net->keypoint_logits(image)));
  EXPECT_TRUE(torch::allclose(out.keypoint_logits, net->keypoint_logits_of_pooled_conv2(pooled)));
  EXPECT_TRUE(torch::allclose(out.keypoint_logits, net->keypoint_logits_on_frozen_encoder(image)));
  EXPECT_THROW(net->keypoint_logits_of_features_8(out.features_8), std::invalid_argument);
  EXPECT_THROW(net->keypoint_logits_of_pooled_conv2(torch::rand({1, 32, 12, 16})), std::invalid_argument);
  FeatureNetworkOptions without = options;
  without.keypoint_branch = false;
  EXPECT_THROW(FeatureNetwork(without)->keypoint_logits_of_pooled_conv2(pooled), std::invalid_argument);
  EXPECT_EQ(net->named_parameters().size(),
            FeatureNetwork(without)->named_parameters().size() + 8);  // conv3a/b, bn3a/b
  const FeatureNetworkOutput eval_out = net->forward(image);
  net->FoldBatchNormForInference();
  EXPECT_TRUE(torch::allclose(net->forward(image).keypoint_logits, eval_out.keypoint_logits, 1e-4, 1e-5));
}

TEST(FeatureNetwork, PixelShuffleOrderMatchesTheCellLayout) {
  // Logit channel c of cell (0, 0) must land at pixel (c / 8, c % 8).
  auto logits = torch::full({1, 65, 1, 1}, -20.0);
  logits[0][8 * 3 + 5][0][0] = 20.0;
  const auto prob = KeypointLogitsToProbability(logits).view({8, 8});
  EXPECT_GT(prob[3][5].item<float>(), 0.99f);
}

// A 1/8 map of a 32 x 16 image: cell (row 1, col 2) covers pixels x 16..23, y 8..15, whose centre is (19.5, 11.5)
// (pixel centres at integers); half way between two cells the sample is their mean. Unit length, differentiable.
TEST(FeatureNetwork, SampleUnitDescriptorsReadsCellCentresAndInterpolatesBetween) {
  auto map = torch::zeros({1, 2, 2, 4});
  map[0][0][1][2] = 3.0;
  map[0][1][1][3] = 4.0;
  map.requires_grad_(true);
  const auto d = SampleUnitDescriptors(map, {19.5f, 11.5f, 23.5f, 11.5f}, 32, 16);
  ASSERT_EQ(d.sizes(), (std::vector<int64_t>{2, 2}));
  EXPECT_NEAR(d[0][0].item<float>(), 1.0f, 1e-6);
  EXPECT_NEAR(d[0][1].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(d[1][0].item<float>(), 0.6f, 1e-6);  // (1.5, 2) / 2.5
  EXPECT_NEAR(d[1][1].item<float>(), 0.8f, 1e-6);
  d.sum().backward();
  EXPECT_TRUE(map.grad().defined());
  EXPECT_EQ(SampleUnitDescriptors(map, {}, 32, 16).size(0), 0);
  EXPECT_THROW(SampleUnitDescriptors(torch::zeros({2, 4}), {1, 1}, 32, 16), std::invalid_argument);
}

// Without batch_norm the module tree is the one of the checkpoints before v7 (no buffers, no bn* modules); with it,
// each 3x3 conv has a BatchNorm whose running statistics move in train() and are what eval() uses.
TEST(FeatureNetwork, BatchNormIsOptionalAndEvalUsesRunningStatistics) {
  torch::manual_seed(3);
  FeatureNetwork plain(FeatureNetworkOptions{});
  EXPECT_TRUE(plain->named_buffers().is_empty());
  FeatureNetworkOptions with_bn;
  with_bn.batch_norm = true;
  FeatureNetwork net(with_bn);
  const auto buffers = net->named_buffers();
  ASSERT_TRUE(buffers.contains("encoder.bn1a.running_mean"));
  ASSERT_TRUE(buffers.contains("keypoint_decoder.bn_a.running_var"));
  ASSERT_TRUE(buffers.contains("descriptor_decoder.bn_a.running_mean"));
  EXPECT_EQ(buffers["encoder.bn4b.running_mean"].size(0), 256);
  // 8 encoder convs + the two decoders' 3x3 convs, 3 buffers each; the 1x1 output convs have none.
  EXPECT_EQ(buffers.size(), 30u);
  EXPECT_EQ(net->named_parameters().size(), plain->named_parameters().size() + 20);

  const auto image = torch::rand({2, 1, 32, 48}) * 0.5 + 0.25;
  net->train();
  const auto before = buffers["encoder.bn1a.running_mean"].clone();
  const auto train_out = net->forward(image);
  EXPECT_FALSE(torch::equal(before, buffers["encoder.bn1a.running_mean"]));
  net->eval();
  const auto eval_a = net->forward(image), eval_b = net->forward(image);
  EXPECT_TRUE(torch::equal(eval_a.keypoint_logits, eval_b.keypoint_logits));  // eval() no longer updates statistics
  EXPECT_FALSE(torch::allclose(eval_a.keypoint_logits, train_out.keypoint_logits));
  EXPECT_TRUE(torch::allclose(eval_a.descriptors.norm(2, 1), torch::ones({2, 2, 3}), 1e-4, 1e-5));
}

TEST(FeatureNetwork, FoldedBatchNormComputesTheSameAsEval) {
  torch::manual_seed(4);
  FeatureNetworkOptions with_bn;
  with_bn.batch_norm = true;
  FeatureNetwork net(with_bn);
  // Statistics and affines away from the identity, so a wrong fold shows.
  torch::NoGradGuard no_grad;
  for (auto& buffer : net->named_buffers()) {
    if (buffer.key().find("running_mean") != std::string::npos) buffer.value().uniform_(-0.2, 0.2);
    if (buffer.key().find("running_var") != std::string::npos) buffer.value().uniform_(0.5, 2.0);
  }
  for (auto& parameter : net->named_parameters()) {
    if (parameter.key().find(".bn") != std::string::npos) parameter.value().uniform_(0.5, 1.5);
  }
  net->eval();
  const auto image = torch::rand({1, 1, 48, 64});
  const auto eval = net->forward(image);
  const auto block = net->dense_features(image, 2);
  net->FoldBatchNormForInference();
  const auto folded = net->forward(image);
  const auto scale = [](const torch::Tensor& t) { return t.abs().max().item<float>(); };
  EXPECT_LT(scale(folded.keypoint_logits - eval.keypoint_logits), 1e-4f * scale(eval.keypoint_logits));
  EXPECT_LT(scale(folded.features_16 - eval.features_16), 1e-4f * scale(eval.features_16));
  EXPECT_LT(scale(folded.descriptors - eval.descriptors), 1e-4f);
  EXPECT_LT(scale(net->dense_features(image, 2) - block), 1e-4f * scale(block));
  // A network without BatchNorm is unchanged.
  FeatureNetwork plain(FeatureNetworkOptions{});
  plain->eval();
  const auto plain_before = plain->forward(image).descriptors;
  plain->FoldBatchNormForInference();
  EXPECT_TRUE(torch::equal(plain->forward(image).descriptors, plain_before));
}

TEST(FeatureNetwork, ChannelsLastWeightsComputeTheSame) {
  // With a keypoint branch, so that every conv of every path is converted; outputs equal up to float rounding.
  torch::manual_seed(6);
  FeatureNetworkOptions options;
  options.keypoint_branch = true;
  FeatureNetwork net(options);
  net->eval();
  torch::NoGradGuard no_grad;
  const auto image = torch::rand({1, 1, 64, 96});
  const auto before = net->forward(image, 2);
  const auto block = net->dense_features(image, 2);
  net->ToChannelsLastForInference();
  for (const auto& p : net->parameters()) {
    if (p.dim() == 4) EXPECT_TRUE(p.is_contiguous(torch::MemoryFormat::ChannelsLast));
  }
  const auto after = net->forward(image, 2);
  const auto scale = [](const torch::Tensor& t) { return t.abs().max().item<float>(); };
  EXPECT_LT(scale(after.keypoint_logits - before.keypoint_logits), 1e-4f * scale(before.keypoint_logits));
  EXPECT_LT(scale(after.descriptors - before.descriptors), 1e-4f);
  EXPECT_LT(scale(after.dense - before.dense), 1e-4f * scale(before.dense));
  EXPECT_LT(scale(net->dense_features(image, 2) - block), 1e-4f * scale(block));
  // Read through contiguous(), the outputs are laid out as before.
  EXPECT_EQ(after.descriptors.contiguous().sizes(), before.descriptors.sizes());
  EXPECT_TRUE(after.descriptors.contiguous().is_contiguous());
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
