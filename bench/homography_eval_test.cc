#include "bench/homography_eval.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "tests/test_support.h"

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

TEST(CanonicalSetName, NamesASetTheSameHoweverItsPathIsSpelled) {
  testing::TempDir temp;
  const std::filesystem::path folder = std::filesystem::canonical(temp.File(""));
  std::filesystem::create_directories(folder / "webcam");
  const std::string want = "webcam:" + (folder / "webcam").string();
  EXPECT_EQ(CanonicalSetName("webcam:" + (folder / "webcam").string()), want);
  EXPECT_EQ(CanonicalSetName("webcam:" + (folder / "webcam").string() + "/"), want);
  EXPECT_EQ(CanonicalSetName("webcam:" + (folder / "webcam" / ".." / "webcam").string()), want);
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(folder / "webcam");
  EXPECT_EQ(CanonicalSetName("webcam:../webcam"), want);  // relative to the working folder
  EXPECT_EQ(CanonicalSetName("photos:list.txt"), "photos:" + (folder / "webcam" / "list.txt").string());
  std::filesystem::current_path(before);
  EXPECT_NE(CanonicalSetName("photos:" + (folder / "webcam").string()), want);  // another kind, another set
  EXPECT_EQ(CanonicalSetName("nokind"), "nokind");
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

namespace superncn {
namespace {

// More draws add pairs after the one-draw set, which stays what it was (older numbers remain comparable).
TEST(MakePhotoWarpPairs, FurtherDrawsFollowTheFirstDrawUnchanged) {
  testing::TempDir temp;
  std::vector<std::string> paths;
  for (int i = 0; i < 3; ++i) {
    cv::Mat bgr(60, 80, CV_8UC3);
    cv::randu(bgr, cv::Scalar::all(0), cv::Scalar::all(255));
    paths.push_back(temp.File("p" + std::to_string(i) + ".png"));
    cv::imwrite(paths.back(), bgr);
  }
  HomographyPairsOptions o;
  o.max_image_size = 80;
  const auto one = MakePhotoWarpPairs(paths, o, /*with_night=*/true);
  o.draws = 3;
  const auto three = MakePhotoWarpPairs(paths, o, /*with_night=*/true);
  ASSERT_EQ(one.size(), 3u);
  ASSERT_EQ(three.size(), 9u);
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(three[i].name, one[i].name);
    EXPECT_EQ(three[i].H, one[i].H);
    EXPECT_EQ(cv::norm(three[i].b.gray, one[i].b.gray, cv::NORM_INF), 0);
  }
  EXPECT_EQ(three[3].name, "p0.png#2");
  EXPECT_EQ(three[8].name, "p2.png#3");
  EXPECT_EQ(three[3].a.key, three[0].a.key);  // the photo's features are computed once
  EXPECT_NE(three[3].b.key, three[0].b.key);
  EXPECT_NE(three[3].H, three[0].H);
  o.max_pairs = 2;  // photos taken from the list, each drawn `draws` times
  EXPECT_EQ(MakePhotoWarpPairs(paths, o, false).size(), 6u);
  o.draws = 0;
  EXPECT_THROW(MakePhotoWarpPairs(paths, o, false), std::invalid_argument);
}

TEST(SignTestPValue, KnownAnswers) {
  EXPECT_DOUBLE_EQ(SignTestPValue(0, 0), 1.0);
  EXPECT_NEAR(SignTestPValue(5, 0), 2.0 / 32, 1e-12);
  EXPECT_NEAR(SignTestPValue(2, 10), 2.0 * (1 + 12 + 66) / 4096, 1e-12);
  EXPECT_DOUBLE_EQ(SignTestPValue(10, 2), SignTestPValue(2, 10));
  EXPECT_DOUBLE_EQ(SignTestPValue(3, 3), 1.0);
}

TEST(ComparePairs, CountsThePairsEachSolvesPairByPair) {
  const double inf = std::numeric_limits<double>::infinity();
  const std::vector<HomographyPairResult> baseline = {{"a", 1.0}, {"b", 2.0}, {"c", 8.0}, {"d", inf}, {"e", 0.5}};
  const std::vector<HomographyPairResult> candidate = {{"a", 3.0}, {"b", 1.0}, {"c", inf}, {"d", 2.9}, {"e", 9.0}};
  const PairedOutcome o = ComparePairs(baseline, candidate, 3.0);
  EXPECT_EQ(o.both, 1);            // b
  EXPECT_EQ(o.only_baseline, 2);   // a (3.0 is not below 3), e
  EXPECT_EQ(o.only_candidate, 1);  // d
  EXPECT_EQ(o.neither, 1);         // c
  EXPECT_DOUBLE_EQ(o.p_value, 1.0);
  std::vector<HomographyPairResult> other = candidate;
  std::swap(other[0], other[1]);  // pairs are compared in place: another order is another set
  EXPECT_THROW(ComparePairs(baseline, other, 3.0), std::invalid_argument);
  std::swap(other[0], other[1]);
  other.pop_back();
  EXPECT_THROW(ComparePairs(baseline, other, 3.0), std::invalid_argument);
}

TEST(PairResults, RoundTripAndNameTheLineOfABadOne) {
  testing::TempDir temp;
  const std::string path = temp.File("pairs.tsv");
  const std::vector<HomographyPairResult> results = {{"x.jpg|y.jpg", 1.25, 0.5, 40},
                                                     {"z.jpg#2", std::numeric_limits<double>::infinity(), 0, 0}};
  {
    std::ofstream out(path);
    WritePairResults(out, "photos:list.txt", "superncn", "superncn (w.pt)", results);
    WritePairResults(out, "photos:list.txt", "sift", "sift", {results[0]});
  }
  const auto read = ReadPairResults(path);
  ASSERT_EQ(read.size(), 2u);
  const auto& back = read.at({CanonicalSetName("photos:list.txt"), "superncn", "superncn (w.pt)"});
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].name, "x.jpg|y.jpg");
  EXPECT_DOUBLE_EQ(back[0].corner_error, 1.25);
  EXPECT_EQ(back[0].num_matches, 40);
  EXPECT_DOUBLE_EQ(back[0].precision_3, 0.5);
  EXPECT_EQ(back[1].corner_error, std::numeric_limits<double>::infinity());
  std::ofstream(path, std::ios::app) << "set\tsift\tsift\tp\tnot-a-number\t3\t0.1\n";
  try {
    ReadPairResults(path);
    ADD_FAILURE() << "a malformed line was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("pairs.tsv:4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace superncn
