#include "util/homography.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace superncn {
namespace {

double Near(double expected) { return 1e-12 * std::max(1.0, std::abs(expected)); }

// Golden values: the evaluation's ground-truth warps (bench/homography_eval.cc: seeded RandomHomography with the
// default options) and the training pairs come from this generator. A change of it changes the reports' pairs.
TEST(Homography, TheSeededWarpsStayTheSame) {
  std::mt19937 rng(2024);
  const Homography expected[3] = {
      {0.81241665619420234, -0.15085048963312608, 59.453242758963064, 0.11212187075778544, 0.93423479311714086,
       -64.344492918230813, -0.00062356765655988155, 0.00016586436847372383, 1},
      {1.3557629396566708, 0.44913792490403659, -184.80852513744782, -0.28872004019231678, 1.1983151189632553,
       26.883889969725246, 0.00047479114719079716, -0.00037444183574201443, 1},
      {1.0383818321292921, 0.29954525383562114, -62.587728552810503, -0.28694862089381579, 1.0823437455357963,
       57.849662295408308, -9.8164803641639147e-05, 0.00011540558207648195, 1}};
  for (const Homography& e : expected) {
    const Homography H = RandomHomography(&rng, 512, 384, HomographyOptions{});
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(H[k], e[k], Near(e[k])) << k;
  }
}

TEST(Homography, CornersProductsAndInversesAgree) {
  const std::array<double, 8> from{0, 0, 100, 0, 100, 80, 0, 80};
  const std::array<double, 8> to{3, -2, 110, 4, 96, 90, -5, 77};
  const Homography H = HomographyFromCorners(from, to);
  EXPECT_DOUBLE_EQ(H[8], 1.0);
  for (int i = 0; i < 4; ++i) {
    double u = 0, v = 0;
    ASSERT_TRUE(ApplyHomography(H, from[2 * i], from[2 * i + 1], &u, &v));
    EXPECT_NEAR(u, to[2 * i], 1e-9);
    EXPECT_NEAR(v, to[2 * i + 1], 1e-9);
  }
  const Homography identity = Multiply(H, Inverse(H));
  const Homography expected = IdentityHomography();
  for (int k = 0; k < 9; ++k) EXPECT_NEAR(identity[k] / identity[8], expected[k], 1e-12) << k;
  EXPECT_THROW(Inverse(Homography{1, 2, 3, 2, 4, 6, 0, 0, 1}), std::invalid_argument);
  // A point sent to infinity is refused.
  double u = 0, v = 0;
  EXPECT_FALSE(ApplyHomography(Homography{1, 0, 0, 0, 1, 0, 1, 0, 0}, 0, 5, &u, &v));
}

TEST(Homography, RandomWarpsStayWithinTheirOptions) {
  std::mt19937 rng(7);
  HomographyOptions mild;
  mild.max_rotation_deg = 10;
  mild.max_scale = 1.1;
  mild.max_perspective = 0.02;
  mild.max_translation = 0.05;
  for (int i = 0; i < 50; ++i) {
    const Homography H = RandomHomography(&rng, 200, 100, mild);
    double u = 0, v = 0;
    ASSERT_TRUE(ApplyHomography(H, 100, 50, &u, &v));
    // The centre moves by the translation, plus what the perspective and scale do about it.
    EXPECT_NEAR(u, 100, 0.05 * 200 + 0.03 * 200 + 1);
    EXPECT_NEAR(v, 50, 0.05 * 100 + 0.03 * 100 + 1);
  }
}

}  // namespace
}  // namespace superncn
