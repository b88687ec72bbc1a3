#include "bench/pose_eval.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <random>

#include "tests/test_support.h"

namespace superncn {
namespace {

cv::Matx33d RotationFromAxisAngle(const cv::Vec3d& r) {
  cv::Matx33d R;
  cv::Rodrigues(r, R);
  return R;
}

// A synthetic pair: random 3D points in front of both cameras, projected exactly.
struct SyntheticPair {
  PosePair pair;
  std::vector<cv::Point2d> p0, p1;
};

SyntheticPair MakeSyntheticPair(double noise_px, unsigned seed) {
  SyntheticPair s;
  s.pair.view0.K = s.pair.view1.K = cv::Matx33d(500, 0, 319.5, 0, 500, 239.5, 0, 0, 1);
  s.pair.R = RotationFromAxisAngle({0.05, -0.2, 0.03});
  s.pair.t = cv::Vec3d(-1.0, 0.1, 0.2);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-2, 2), z(4, 8);
  std::normal_distribution<double> n(0, noise_px);
  for (int i = 0; i < 300; ++i) {
    const cv::Vec3d X(xy(rng), xy(rng), z(rng));
    const cv::Vec3d Y = s.pair.R * X + s.pair.t;
    if (Y[2] <= 0.1) continue;
    const cv::Vec3d a = s.pair.view0.K * X, b = s.pair.view1.K * Y;
    s.p0.emplace_back(a[0] / a[2] + (noise_px > 0 ? n(rng) : 0), a[1] / a[2] + (noise_px > 0 ? n(rng) : 0));
    s.p1.emplace_back(b[0] / b[2] + (noise_px > 0 ? n(rng) : 0), b[1] / b[2] + (noise_px > 0 ? n(rng) : 0));
  }
  return s;
}

TEST(PoseEval, ExactMatchesUnderAKnownPoseGiveZeroError) {
  const SyntheticPair s = MakeSyntheticPair(0.0, 1);
  const PoseError e = EstimatePoseError(s.pair, s.p0, s.p1, 1.0, 1.0);
  EXPECT_LT(e.rotation_deg, 0.01);
  EXPECT_LT(e.translation, 0.001);
  EXPECT_GT(e.num_inliers, 250);
}

TEST(PoseEval, NoisyMatchesGiveSmallErrorsAndTooFewMatchesFail) {
  const SyntheticPair s = MakeSyntheticPair(0.5, 2);
  const PoseError e = EstimatePoseError(s.pair, s.p0, s.p1, 1.0, 1.0);
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_LT(e.translation, 0.1);
  const std::vector<cv::Point2d> four(s.p0.begin(), s.p0.begin() + 4), four1(s.p1.begin(), s.p1.begin() + 4);
  const PoseError fail = EstimatePoseError(s.pair, four, four1, 1.0, 1.0);
  EXPECT_EQ(fail.rotation_deg, std::numeric_limits<double>::infinity());
  const PoseMetrics m = SummarisePose({e, fail});
  EXPECT_EQ(m.num_pairs, 2);  // a failure is counted, not dropped
  EXPECT_DOUBLE_EQ(m.rotation_success[2], 0.5);
}

TEST(PoseEval, ErrorsOfKnownPerturbations) {
  double r = 0, t = 0;
  const cv::Matx33d R = RotationFromAxisAngle({0, 0, 0.3});
  RelativePoseErrors(R, {1, 0, 0}, R * RotationFromAxisAngle({0, 5 * CV_PI / 180, 0}), {2, 0, 0}, &r, &t);
  EXPECT_NEAR(r, 5.0, 1e-9);
  EXPECT_NEAR(t, 0.0, 1e-12);  // the estimate's scale is free
  RelativePoseErrors(R, {1, 0, 0}, R, {0, 1, 0}, &r, &t);
  EXPECT_NEAR(t, std::sqrt(2.0), 1e-12);
}

// The loaders' conventions on the real ground truth: strecha's R is camera-to-world, so every pair's relative pose
// must be a rotation and |t| the distance between the .camera centres; middlebury pairs wrap around the ring.
TEST(PoseEval, LoadersOnRealGroundTruth) {
  SUPERNCN_REQUIRE_SHARED_DATA(strecha, "eval/strecha/fountain-P11");
  const auto pairs = LoadStrechaPairs(strecha, "fountain");
  ASSERT_EQ(pairs.size(), 55u);
  const auto centres = LoadStrechaCentres(strecha);
  ASSERT_EQ(centres.size(), 11u);
  const double d01 = cv::norm(centres.at("0000.jpg") - centres.at("0001.jpg"));
  EXPECT_NEAR(cv::norm(pairs[0].t), d01, 1e-4);  // the files' R is orthonormal to ~1e-6
  EXPECT_NEAR(cv::determinant(pairs[0].R), 1.0, 1e-5);
  // Neighbouring strecha views look at the same fountain: a small relative rotation (< 30 deg).
  double r = 0, t = 0;
  RelativePoseErrors(pairs[0].R, pairs[0].t, cv::Matx33d::eye(), pairs[0].t, &r, &t);
  EXPECT_LT(r, 30.0);
  SUPERNCN_REQUIRE_SHARED_DATA(temple, "eval/middlebury_mview/templeSparseRing");
  const auto ring = LoadMiddleburyPairs(temple, "temple");
  EXPECT_EQ(ring.size(), 16u);
  SUPERNCN_REQUIRE_SHARED_DATA(scannet, "eval/scannet_sample");
  EXPECT_EQ(LoadSuperGluePairs(scannet + "/scannet_sample_pairs_with_gt.txt", scannet + "/images", "s").size(), 15u);
  SUPERNCN_REQUIRE_SHARED_DATA(aachen, "eval/aachen_night_sample");
  const auto aachen_pairs = LoadColmapPosePairs(aachen + "/poses_intrinsics.txt", aachen, "a");
  EXPECT_EQ(aachen_pairs.size(), 6u);
  EXPECT_NEAR(cv::determinant(aachen_pairs[0].R), 1.0, 1e-5);
}

}  // namespace
}  // namespace superncn
