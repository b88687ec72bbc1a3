#include "bench/correspondence_eval.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "tests/test_support.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;

// Random 3D points seen by two cameras (pixel-centre convention), projected exactly.
struct StereoPoints {
  std::vector<cv::Point2d> a, b;
};

StereoPoints MakeStereoPoints(int n, unsigned seed) {
  const cv::Matx33d K(600, 0, 319.5, 0, 600, 239.5, 0, 0, 1);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.03, -0.25, 0.05), R);
  const cv::Vec3d t(-1.0, 0.05, 0.1);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> xy(-2, 2), z(4, 9);
  StereoPoints s;
  while (static_cast<int>(s.a.size()) < n) {
    const cv::Vec3d X(xy(rng), xy(rng), z(rng));
    const cv::Vec3d pa = K * X, pb = K * (R * X + t);
    s.a.emplace_back(pa[0] / pa[2], pa[1] / pa[2]);
    s.b.emplace_back(pb[0] / pb[2], pb[1] / pb[2]);
  }
  return s;
}

CorrespondencePair GroundTruthPair(const StereoPoints& gt) {
  CorrespondencePair p;
  p.name = "synthetic";
  p.gt_a = gt.a;
  p.gt_b = gt.b;
  return p;
}

TEST(CorrespondenceEval, TrueMatchesRecallEveryCorrespondence) {
  const StereoPoints gt = MakeStereoPoints(20, 1);
  const StereoPoints matches = MakeStereoPoints(300, 2);  // other points of the same scene
  const CorrespondenceScore s = ScoreCorrespondences(GroundTruthPair(gt), matches.a, matches.b);
  EXPECT_EQ(s.num_matches, 300);
  EXPECT_GT(s.num_inliers, 280);
  for (double r : s.recall) EXPECT_DOUBLE_EQ(r, 1.0);
}

TEST(CorrespondenceEval, WrongMatchesOrTooFewScoreZero) {
  const StereoPoints gt = MakeStereoPoints(20, 1);
  StereoPoints matches = MakeStereoPoints(300, 2);
  std::mt19937 rng(3);
  std::shuffle(matches.b.begin(), matches.b.end(), rng);  // every match wrong
  const CorrespondenceScore wrong = ScoreCorrespondences(GroundTruthPair(gt), matches.a, matches.b);
  EXPECT_LT(wrong.recall[0], 0.5);

  const StereoPoints few = MakeStereoPoints(kMinFundamentalMatches - 1, 4);
  const CorrespondenceScore too_few = ScoreCorrespondences(GroundTruthPair(gt), few.a, few.b);
  EXPECT_EQ(too_few.num_matches, kMinFundamentalMatches - 1);
  for (double r : too_few.recall) EXPECT_EQ(r, 0.0);
}

TEST(CorrespondenceEval, SummaryCountsLostPairs) {
  CorrespondenceScore good{{1.0, 1.0, 1.0}, 100, 90}, lost{{0.0, 0.2, 0.4}, 30, 10};
  const CorrespondenceSummary s = SummariseCorrespondences({good, lost});
  EXPECT_EQ(s.num_pairs, 2);
  EXPECT_DOUBLE_EQ(s.mean_recall[1], 0.6);
  EXPECT_DOUBLE_EQ(s.mean_matches, 65);
  EXPECT_EQ(s.pairs_below_half, 1);
}

TEST(CorrespondenceEval, LoaderNamesTheFileOfABadLineOrAMissingImage) {
  testing::TempDir temp;
  const fs::path dir = temp.path();
  fs::create_directories(dir / "fundamental");
  const cv::Mat image(32, 48, CV_8UC1, cv::Scalar(128));
  cv::imwrite((dir / "fundamental/xA.jpg").string(), image);
  cv::imwrite((dir / "fundamental/xB.jpg").string(), image);
  std::ofstream(dir / "fundamental/x_corr.txt") << "1 2 3 4\n5 6 7 8\n";
  const auto pairs = LoadCorrespondencePairs(dir.string());
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].name, "x");
  EXPECT_EQ(pairs[0].gt_b[1], cv::Point2d(7, 8));

  std::ofstream(dir / "fundamental/x_corr.txt") << "1 2 3 4\n5 6 seven 8\n";
  try {
    LoadCorrespondencePairs(dir.string());
    ADD_FAILURE() << "a malformed line was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("x_corr.txt:2"), std::string::npos) << e.what();
  }
  fs::remove(dir / "fundamental/xB.jpg");
  try {
    LoadCorrespondencePairs(dir.string());
    ADD_FAILURE() << "a pair without its image was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("xB.jpg"), std::string::npos) << e.what();
  }
}

// The real split: its 48 pairs load, and the protocol scores the ground truth itself (as matches) near 1 where it
// has enough points for F; a half-pixel convention error would not show here, a swapped A/B or a wrong F would.
TEST(CorrespondenceEval, MagsacPairsGroundTruthScoresItself) {
  SUPERNCN_REQUIRE_SHARED_DATA(dir, "train/multiview/magsac_pairs");
  const auto pairs = LoadCorrespondencePairs(dir);
  EXPECT_EQ(pairs.size(), 48u);
  double recall_10 = 0;
  int scored = 0;
  for (const auto& p : pairs) {
    if (p.gt_a.size() < 50) continue;  // manual points: too few for a stable F of their own
    recall_10 += ScoreCorrespondences(p, p.gt_a, p.gt_b).recall[1];
    ++scored;
  }
  ASSERT_GT(scored, 10);
  EXPECT_GT(recall_10 / scored, 0.9);
}

}  // namespace
}  // namespace superncn
