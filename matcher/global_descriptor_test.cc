#include "matcher/global_descriptor.h"

#include <gtest/gtest.h>

#include <cmath>

namespace superncn {
namespace {

TEST(GlobalDescriptor, PoolsEachChannelAndNormalises) {
  // Two channels over 2 cells: channel 0 = {1, 3}, channel 1 = {-2, 0}.
  const std::vector<float> map = {1, 3, -2, 0};
  const auto mean = GlobalDescriptor(map, 2, 1, 2, GlobalPooling::kMean);  // (2, -1) / sqrt(5)
  EXPECT_NEAR(mean[0], 2 / std::sqrt(5.0), 1e-6);
  EXPECT_NEAR(mean[1], -1 / std::sqrt(5.0), 1e-6);
  const auto gem = GlobalDescriptor(map, 2, 1, 2, GlobalPooling::kGem);  // ((1 + 27) / 2)^(1/3), 0: negatives are cut
  EXPECT_NEAR(gem[0], 1.0, 1e-6);
  EXPECT_NEAR(gem[1], 0.0, 1e-6);
  const auto max = GlobalDescriptor(map, 2, 1, 2, GlobalPooling::kMax);  // (3, 0)
  EXPECT_NEAR(max[0], 1.0, 1e-6);
  EXPECT_THROW(GlobalDescriptor(map, 3, 1, 2, GlobalPooling::kMean), std::invalid_argument);
  EXPECT_THROW(ParseGlobalPooling("netvlad"), std::invalid_argument);
  EXPECT_EQ(GlobalPoolingName(ParseGlobalPooling("gem")), "gem");
}

TEST(NearestNeighbours, MostSimilarFirstTiesToTheLowerIndexNeverItself) {
  // Unit vectors at angles 0, 10, 20 and 90 degrees; the last two copies are equal, so they tie.
  auto unit = [](double deg) {
    return std::vector<float>{float(std::cos(deg * M_PI / 180)), float(std::sin(deg * M_PI / 180))};
  };
  std::vector<float> d;
  for (double a : {0.0, 10.0, 20.0, 90.0, 90.0}) {
    const auto u = unit(a);
    d.insert(d.end(), u.begin(), u.end());
  }
  const auto nn = NearestNeighbours(d, 5, 2, 2);
  EXPECT_EQ(nn[0], (std::vector<int>{1, 2}));
  EXPECT_EQ(nn[1], (std::vector<int>{0, 2}));
  EXPECT_EQ(nn[3], (std::vector<int>{4, 2}));
  EXPECT_EQ(nn[4], (std::vector<int>{3, 2}));
  EXPECT_EQ(NearestNeighbours(d, 5, 2, 10)[0].size(), 4u);
}

}  // namespace
}  // namespace superncn
