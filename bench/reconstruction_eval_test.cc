#include "bench/reconstruction_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "tests/test_support.h"

namespace superncn {
namespace {

TEST(ReconstructionEval, SimilarityAlignmentRecoversAKnownTransform) {
  const std::map<std::string, cv::Vec3d> gt = {
      {"a", {0, 0, 0}}, {"b", {1, 0, 0}}, {"c", {0, 2, 0}}, {"d", {0, 0, 3}}, {"e", {1, 1, 1}}};
  // estimated = 0.5 * Rz(90 deg) * gt + (3, -1, 2)
  std::map<std::string, cv::Vec3d> est;
  for (const auto& [name, c] : gt) est[name] = 0.5 * cv::Vec3d(-c[1], c[0], c[2]) + cv::Vec3d(3, -1, 2);
  est["not_in_gt"] = {100, 100, 100};
  const auto errors = AlignedCentreErrors(est, gt);
  ASSERT_EQ(errors.size(), 5u);
  for (double e : errors) EXPECT_LT(e, 1e-9);
  est["e"] += cv::Vec3d(0.5, 0, 0);  // one wrong camera gives a visible error
  double worst = 0;
  for (double e : AlignedCentreErrors(est, gt)) worst = std::max(worst, e);
  EXPECT_GT(worst, 0.3);
  EXPECT_TRUE(AlignedCentreErrors({{"a", {0, 0, 0}}}, gt).empty());
}

TEST(ReconstructionEval, ReadsCentresFromAColmapTextModel) {
  ::superncn::testing::TempDir dir;
  const std::string path = dir.path() + "/images.txt";
  std::ofstream(path) << "# Image list with two lines of data per image:\n"
                      << "1 1 0 0 0 1 2 3 1 a.jpg\n10 20 -1 30 40 -1\n"
                      << "2 0.7071067811865476 0 0.7071067811865476 0 0 0 5 1 b.jpg\n\n";
  const auto c = ReadModelCentres(path);
  ASSERT_EQ(c.size(), 2u);
  EXPECT_NEAR(c.at("a.jpg")[0], -1, 1e-12);  // C = -R^T t with R = I
  EXPECT_NEAR(c.at("a.jpg")[2], -3, 1e-12);
  // 90 deg about y: R^T (0, 0, 5) = (-5, 0, 0) -> C = (5, 0, 0)
  EXPECT_NEAR(c.at("b.jpg")[0], 5, 1e-9);
  EXPECT_NEAR(c.at("b.jpg")[2], 0, 1e-9);
}

}  // namespace
}  // namespace superncn
