#include "bench/classical_features.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <random>
#include <set>

#include "bench/gms.h"

namespace superncn {
namespace {

cv::Mat TexturedImage(int seed) {
  cv::Mat img(240, 320, CV_8UC1, cv::Scalar(90));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> x(0, 319), y(0, 239), c(0, 255), r(3, 15);
  for (int i = 0; i < 150; ++i) cv::circle(img, {x(rng), y(rng)}, r(rng), cv::Scalar(c(rng)), cv::FILLED);
  return img;
}

TEST(ClassicalFeatures, MatchesAShiftedImageOneToOneAndInConventionOfColmap) {
  const cv::Mat a = TexturedImage(1);
  cv::Mat b;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 7, 0, 1, -4);
  cv::warpAffine(a, b, shift, a.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(90));
  for (const char* name : {"sift", "akaze", "orb_gms"}) {
    ClassicalOptions o;
    o.method = ClassicalMethodFromName(name);
    const auto fa = DetectClassical(a, o), fb = DetectClassical(b, o);
    const FeatureMatches m = MatchClassical(fa, fb, o);
    ASSERT_GT(m.size(), 20u) << name;
    int correct = 0;
    std::set<uint32_t> used;
    for (const auto& mm : m) {
      const cv::Point2f d = fb.keypoints[mm.idx2].pt - fa.keypoints[mm.idx1].pt;
      correct += std::abs(d.x - 7) < 1.5 && std::abs(d.y + 4) < 1.5;
      EXPECT_TRUE(used.insert(mm.idx2).second) << name << ": not one-to-one";
    }
    EXPECT_GT(correct, 0.9 * m.size()) << name;
  }
  ClassicalOptions o;
  const auto f = DetectClassical(a, o);
  const Keypoints kp = ToColmapKeypoints(f);
  EXPECT_FLOAT_EQ(kp.data[0], f.keypoints[0].pt.x + 0.5f);
}

TEST(Gms, KeepsConsistentMotionAndDropsRandomMatches) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 400);
  std::vector<cv::KeyPoint> k1, k2;
  std::vector<cv::DMatch> matches;
  for (int i = 0; i < 2000; ++i) {
    const cv::Point2f p(u(rng), u(rng));
    k1.emplace_back(p, 1.f);
    const bool good = i % 2 == 0;
    k2.emplace_back(good ? cv::Point2f(p.x * 0.9f + 10, p.y * 0.9f + 5) : cv::Point2f(u(rng), u(rng)), 1.f);
    matches.emplace_back(i, i, 0.f);
  }
  const auto kept = FilterMatchesGms({400, 400}, {400, 400}, k1, k2, matches, GmsOptions{});
  int good = 0;
  for (int i : kept) good += i % 2 == 0;
  EXPECT_GT(good, 700);  // most of the 1000 consistent matches
  EXPECT_LT(static_cast<int>(kept.size()) - good, 50);
}

}  // namespace
}  // namespace superncn
