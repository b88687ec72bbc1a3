#include "bench/homography_eval.h"

#include <gtest/gtest.h>

#include <limits>
#include <opencv2/imgproc.hpp>

namespace superncn {
namespace {

// Exact matches under a known homography score perfectly; a constant 4 px offset fails at 3 px and passes at 5.
TEST(HomographyEval, KnownAnswers) {
  HomographyPair p;
  p.a = {"a", cv::Mat(100, 120, CV_8UC1, cv::Scalar(0))};
  p.b = {"b", p.a.gray.clone()};
  p.H = cv::Matx33d(1.1, 0.05, 3, -0.02, 0.95, 4, 1e-4, 0, 1);
  const std::vector<HomographyPair> pairs = {p};
  auto exact = [&](double offset) {
    return MakeFunctionMethod("exact", [&p, offset](const EvalView&, const EvalView&, std::vector<cv::Point2f>* pa,
                                                    std::vector<cv::Point2f>* pb) {
      for (int y = 5; y < 100; y += 10) {
        for (int x = 5; x < 120; x += 10) {
          const cv::Vec3d q = p.H * cv::Vec3d(x, y, 1);
          pa->emplace_back(x + 0.5f, y + 0.5f);  // COLMAP convention
          pb->emplace_back(static_cast<float>(q[0] / q[2] + 0.5 + offset), static_cast<float>(q[1] / q[2] + 0.5));
        }
      }
    });
  };
  const HomographyMetrics perfect = EvaluateHomography("known", pairs, exact(0.0).get());
  EXPECT_DOUBLE_EQ(perfect.success_3, 1.0);
  EXPECT_DOUBLE_EQ(perfect.precision.at(3), 1.0);
  const HomographyMetrics shifted = EvaluateHomography("known", pairs, exact(4.0).get());
  EXPECT_DOUBLE_EQ(shifted.success_3, 0.0);
  EXPECT_DOUBLE_EQ(shifted.success_5, 1.0);
  EXPECT_DOUBLE_EQ(shifted.precision.at(3), 0.0);
  const auto nothing = MakeFunctionMethod(
      "none", [](const EvalView&, const EvalView&, std::vector<cv::Point2f>*, std::vector<cv::Point2f>*) {});
  std::vector<HomographyPairResult> per_pair;
  const HomographyMetrics none = EvaluateHomography("known", pairs, nothing.get(), &per_pair);
  ASSERT_EQ(per_pair.size(), 1u);
  EXPECT_EQ(per_pair[0].corner_error, std::numeric_limits<double>::infinity());
  EXPECT_DOUBLE_EQ(none.success_10, 0.0);  // a failure, not dropped
  EXPECT_EQ(none.num_pairs, 1);
  EXPECT_EQ(none.repeatability_3, -1);  // a function method has no per-image keypoints
  EXPECT_EQ(MeanCornerError(p.H, cv::Mat(), p.a.gray.size()), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace superncn

namespace superncn {
namespace {

TEST(Repeatability, CountsKeypointsWithAPartnerWithinThresholdOverThoseThatLandInside) {
  const cv::Matx33d right5(1, 0, 5, 0, 1, 0, 0, 0, 1);  // B = A moved 5 px right
  const cv::Size size(100, 100);
  // A(10,10) -> (15,10): B has (15.5,10); A(20,20) -> (25,20): nothing near; A(97,50) -> (102,50): outside B.
  // B(15.5,10) -> (10.5,10): A has (10,10).  Inside: 3, repeated: 2.
  const std::vector<cv::Point2f> ka = {{10, 10}, {20, 20}, {97, 50}}, kb = {{15.5f, 10}};
  EXPECT_NEAR(Repeatability(ka, kb, right5, size, size, 3.0), 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(Repeatability(ka, kb, right5, size, size, 0.4), 0.0, 1e-9);  // 0.5 px off: not within 0.4
  EXPECT_EQ(Repeatability({}, {}, right5, size, size, 3.0), 0.0);
}

}  // namespace
}  // namespace superncn
