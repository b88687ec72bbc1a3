#include "matcher/keypoint_map.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>

namespace superncn {
namespace {

cv::Mat RandomImage(int width, int height) {
  cv::Mat image(height, width, CV_32F);
  cv::randu(image, 0.0, 1.0);
  cv::GaussianBlur(image, image, cv::Size(0, 0), 1.5);
  return image;
}

FeatureNetwork SmallNetwork() {
  torch::manual_seed(3);
  FeatureNetworkOptions options;
  options.stem_channels = 8;
  options.batch_norm = true;
  FeatureNetwork net(options);
  net->eval();
  return net;
}

// One pass is the network's probability map; logits passed in are used instead of a second pass.
TEST(KeypointMap, OnePassIsTheNetworksProbabilityMap) {
  FeatureNetwork net = SmallNetwork();
  const cv::Mat image = RandomImage(64, 48);
  const torch::Tensor t = torch::from_blob(image.data, {1, 1, 48, 64}, torch::kFloat).clone();
  const torch::Tensor logits = net->forward(t).keypoint_logits;
  const torch::Tensor expected = KeypointLogitsToProbability(logits).view({48, 64}).contiguous();
  const cv::Mat map = KeypointProbabilityMap(net, image, 0, 0);
  ASSERT_EQ(map.size(), image.size());
  ASSERT_EQ(map.type(), CV_32F);
  EXPECT_TRUE(torch::allclose(torch::from_blob(map.data, {48, 64}, torch::kFloat), expected, 1e-5, 1e-6));
  // Logits passed in are what the map shows: here another image's, so the map is that image's.
  const cv::Mat other = RandomImage(64, 48);
  const torch::Tensor other_logits =
      net->keypoint_logits(torch::from_blob(other.data, {1, 1, 48, 64}, torch::kFloat).clone());
  EXPECT_EQ(cv::norm(KeypointProbabilityMap(net, image, 0, 0, other_logits), KeypointProbabilityMap(net, other, 0, 0)),
            0.0);
}

// Adaptation is seeded: the same seed gives the same map, another seed or no warps another one.
TEST(KeypointMap, AdaptedMapIsSeeded) {
  FeatureNetwork net = SmallNetwork();
  const cv::Mat image = RandomImage(80, 64);
  const cv::Mat a = KeypointProbabilityMap(net, image, 3, 5), b = KeypointProbabilityMap(net, image, 3, 5);
  EXPECT_EQ(cv::norm(a, b), 0.0);
  EXPECT_GT(cv::norm(a, KeypointProbabilityMap(net, image, 3, 6)), 1e-4);
  EXPECT_GT(cv::norm(a, KeypointProbabilityMap(net, image, 0, 5)), 1e-4);
}

// Smaller warps are a different map of the image's size; scale 1 is the full-size warps' map exactly.
TEST(KeypointMap, WarpScaleRendersTheWarpsSmaller) {
  FeatureNetwork net = SmallNetwork();
  const cv::Mat image = RandomImage(160, 96);
  const cv::Mat full = KeypointProbabilityMap(net, image, 2, 5);
  EXPECT_EQ(cv::norm(full, KeypointProbabilityMap(net, image, 2, 5, {}, 1.0)), 0.0);
  const cv::Mat half = KeypointProbabilityMap(net, image, 2, 5, {}, 0.5);
  ASSERT_EQ(half.size(), image.size());
  EXPECT_GT(cv::norm(full, half), 1e-4);
  EXPECT_EQ(WarpSizeOf(1600, 1072, 0.5), cv::Size(800, 544));  // 536 rounds to the encoder's 16
  EXPECT_EQ(WarpSizeOf(160, 96, 0.05), cv::Size(16, 16));
  EXPECT_THROW(WarpSizeOf(160, 96, 0.0), std::invalid_argument);
  EXPECT_THROW(WarpSizeOf(160, 96, 1.5), std::invalid_argument);
}

TEST(KeypointMap, RefusesImagesTheEncoderCannotTake) {
  FeatureNetwork net = SmallNetwork();
  EXPECT_THROW(KeypointProbabilityMap(net, RandomImage(64, 40), 0, 0), std::invalid_argument);
  cv::Mat bytes(48, 64, CV_8U, cv::Scalar(3));
  EXPECT_THROW(KeypointProbabilityMap(net, bytes, 0, 0), std::invalid_argument);
}

// Only the flat half is marked: a window of 9 x 9 pixels sees texture from 4 px beyond the texture's edge.
TEST(KeypointMap, FlatRegionsGetNoKeypoints) {
  cv::Mat image(32, 64, CV_32F, cv::Scalar(0.5f));
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  for (int y = 0; y < 32; ++y) {
    for (int x = 32; x < 64; ++x) image.at<float>(y, x) = u(rng);
  }
  cv::Mat prob(32, 64, CV_32F, cv::Scalar(0.01f));
  SuppressFlatRegions(image, 0.5f, &prob);
  for (int y = 0; y < 32; ++y) {
    EXPECT_EQ(prob.at<float>(y, 10), -1.0f) << y;  // flat
    EXPECT_EQ(prob.at<float>(y, 28), 0.01f) << y;  // within 4 px of the texture
    EXPECT_EQ(prob.at<float>(y, 50), 0.01f) << y;  // textured
  }
  cv::Mat untouched(32, 64, CV_32F, cv::Scalar(0.01f));
  SuppressFlatRegions(image, 0.0f, &untouched);
  EXPECT_EQ(cv::countNonZero(untouched != 0.01f), 0);
  cv::Mat wrong(16, 64, CV_32F, cv::Scalar(0));
  EXPECT_THROW(SuppressFlatRegions(image, 0.5f, &wrong), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
