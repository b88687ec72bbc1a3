#include "matcher/local_consistency.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace superncn {
namespace {

// Matches on a jittered 12 px grid over a 320x240 image, B = a perspective warp of A plus sub-pixel noise; every
// fifth match is displaced by 5-12 px in B (the merge's typical wrong-keypoint error).
struct Scene {
  std::vector<float> xy_a, xy_b;
  std::vector<bool> displaced;
};

Scene MakeScene(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-3, 3), noise(-0.4f, 0.4f), offset(5, 12), angle(0, 6.2832f);
  Scene s;
  int k = 0;
  for (float y = 8; y < 232; y += 12) {
    for (float x = 8; x < 312; x += 12, ++k) {
      const float ax = x + jitter(rng), ay = y + jitter(rng);
      // A mild homography: rotation ~10 degrees, scale ~1.1, some perspective.
      const double w = 1 + 2e-4 * ax + 1e-4 * ay;
      float bx = static_cast<float>((1.08 * ax - 0.19 * ay + 20) / w) + noise(rng);
      float by = static_cast<float>((0.19 * ax + 1.08 * ay - 10) / w) + noise(rng);
      const bool wrong = k % 5 == 0;
      if (wrong) {
        const float r = offset(rng), t = angle(rng);
        bx += r * std::cos(t);
        by += r * std::sin(t);
      }
      s.xy_a.insert(s.xy_a.end(), {ax, ay});
      s.xy_b.insert(s.xy_b.end(), {bx, by});
      s.displaced.push_back(wrong);
    }
  }
  return s;
}

LocalConsistencyOptions ThreePixels() {
  LocalConsistencyOptions o;
  o.max_residual = 3.0f;
  return o;
}

TEST(LocalConsistency, KeepsTheSmoothWarpAndRejectsDisplacedKeypoints) {
  const Scene s = MakeScene(1);
  const std::vector<bool> keep = LocallyConsistentMatches(s.xy_a, s.xy_b, ThreePixels());
  ASSERT_EQ(keep.size(), s.displaced.size());
  int correct = 0, correct_kept = 0, wrong = 0, wrong_kept = 0;
  for (size_t i = 0; i < keep.size(); ++i) {
    (s.displaced[i] ? wrong : correct) += 1;
    (s.displaced[i] ? wrong_kept : correct_kept) += keep[i] ? 1 : 0;
  }
  EXPECT_GE(correct_kept, 0.97 * correct) << correct_kept << " / " << correct;
  EXPECT_LE(wrong_kept, 0.05 * wrong) << wrong_kept << " / " << wrong;
}

TEST(LocalConsistency, OffKeepsEverything) {
  const Scene s = MakeScene(2);
  LocalConsistencyOptions off;
  off.max_residual = 0;
  const std::vector<bool> keep = LocallyConsistentMatches(s.xy_a, s.xy_b, off);
  EXPECT_EQ(std::count(keep.begin(), keep.end(), true), static_cast<long>(keep.size()));
}

TEST(LocalConsistency, RejectsAMatchWithTooFewNeighbours) {
  Scene s = MakeScene(3);
  // A correct-looking match far from all others (the neighbour radius is 64 px).
  s.xy_a.insert(s.xy_a.end(), {900, 900});
  s.xy_b.insert(s.xy_b.end(), {900, 900});
  const std::vector<bool> keep = LocallyConsistentMatches(s.xy_a, s.xy_b, ThreePixels());
  EXPECT_FALSE(keep.back());
  EXPECT_TRUE(LocallyConsistentMatches({}, {}, ThreePixels()).empty());
}

TEST(LocalConsistency, DoesNotDependOnTheOrderOfTheMatches) {
  const Scene s = MakeScene(4);
  const int n = static_cast<int>(s.displaced.size());
  Scene reversed;
  for (int i = n - 1; i >= 0; --i) {
    reversed.xy_a.insert(reversed.xy_a.end(), {s.xy_a[2 * i], s.xy_a[2 * i + 1]});
    reversed.xy_b.insert(reversed.xy_b.end(), {s.xy_b[2 * i], s.xy_b[2 * i + 1]});
  }
  const std::vector<bool> forward = LocallyConsistentMatches(s.xy_a, s.xy_b, ThreePixels());
  const std::vector<bool> backward = LocallyConsistentMatches(reversed.xy_a, reversed.xy_b, ThreePixels());
  int differ = 0;
  for (int i = 0; i < n; ++i) differ += forward[i] != backward[n - 1 - i] ? 1 : 0;
  // The seeded hypotheses follow the index, so a borderline match may flip; the decisions must agree almost always.
  EXPECT_LE(differ, n / 100 + 1);
}

TEST(LocalConsistency, ThreadsDoNotChangeTheDecisions) {
  const Scene s = MakeScene(6);  // ~500 matches: several chunks of work
  const std::vector<bool> one = LocallyConsistentMatches(s.xy_a, s.xy_b, ThreePixels());
  LocalConsistencyOptions threaded = ThreePixels();
  threaded.num_threads = 3;
  EXPECT_EQ(LocallyConsistentMatches(s.xy_a, s.xy_b, threaded), one);
  int kept = 0;
  for (bool k : one) kept += k ? 1 : 0;
  EXPECT_GT(kept, 0);
  EXPECT_LT(kept, static_cast<int>(one.size()));
}

TEST(LocalConsistency, RefusesBadOptionsAndShapes) {
  LocalConsistencyOptions o = ThreePixels();
  o.min_support = 2;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = ThreePixels();
  o.num_neighbours = 4;  // below min_support 5
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = ThreePixels();
  o.max_residual = -1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = ThreePixels();
  o.radius = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = ThreePixels();
  o.num_threads = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  EXPECT_THROW(LocallyConsistentMatches({1, 2}, {1, 2, 3, 4}, ThreePixels()), std::invalid_argument);
  EXPECT_THROW(LocallyConsistentMatches({1, 2, 3}, {1, 2, 3}, ThreePixels()), std::invalid_argument);
}

// Guided matching: half of the correct matches are given; every other A keypoint has its true B keypoint (similar
// descriptor), a look-alike 2 px away with the opposite descriptor and a far B keypoint with the same descriptor. The
// scene's displaced matches have their B keypoint 5-12 px off the warp. Guided matching pairs the undisplaced ones
// with their true keypoint, and nothing else.
TEST(LocalConsistency, GuidedMatchingRecoversTheTrueKeypointNearThePrediction) {
  Scene s = MakeScene(5);
  const int n = static_cast<int>(s.displaced.size());
  const int dim = 4;
  std::vector<float> xy_b, desc_a, desc_b;
  std::vector<std::pair<int, int>> given;
  std::vector<int> true_b(n, -1);
  std::mt19937 rng(11);
  std::normal_distribution<float> g(0, 1);
  auto unit = [&](std::vector<float>* out, std::vector<float> v) {
    float norm = 0;
    for (float x : v) norm += x * x;
    for (float x : v) out->push_back(x / std::sqrt(norm));
  };
  for (int i = 0; i < n; ++i) {
    std::vector<float> d = {g(rng), g(rng), g(rng), g(rng)};
    unit(&desc_a, d);
    const float bx = s.xy_b[2 * i], by = s.xy_b[2 * i + 1];
    true_b[i] = static_cast<int>(xy_b.size() / 2);
    xy_b.insert(xy_b.end(), {bx, by});
    unit(&desc_b, {d[0] + 0.1f * g(rng), d[1] + 0.1f * g(rng), d[2] + 0.1f * g(rng), d[3] + 0.1f * g(rng)});
    if (i % 2 == 0 && !s.displaced[i]) {
      given.emplace_back(i, true_b[i]);
    } else {
      xy_b.insert(xy_b.end(), {bx + 2, by});  // a look-alike position, a dissimilar descriptor
      unit(&desc_b, {-d[0], -d[1], -d[2], -d[3]});
      xy_b.insert(xy_b.end(), {bx + 40, by});  // the same descriptor far from the prediction
      unit(&desc_b, d);
    }
  }
  const std::vector<GuidedMatch> guided =
      GuidedMatches(s.xy_a, xy_b, given, desc_a.data(), desc_b.data(), dim, ThreePixels(), 0.6f);
  int expected = 0, right = 0, wrong = 0;
  auto is_given = [&](int i) { return i % 2 == 0 && !s.displaced[i]; };
  for (int i = 0; i < n; ++i) expected += !is_given(i) && !s.displaced[i] ? 1 : 0;
  for (const GuidedMatch& m : guided) {
    ASSERT_FALSE(is_given(m.idx_a)) << "a given match was matched again";
    (m.idx_b == true_b[m.idx_a] ? right : wrong) += 1;
    EXPECT_GE(m.similarity, 0.6f);
  }
  // Odd, undisplaced A keypoints: their true B keypoint is where the warp puts them.
  EXPECT_GE(right, 0.95 * expected) << right << " / " << expected;
  // Displaced ones have their "true" B keypoint 5-12 px off the warp: out of reach, and nothing else qualifies.
  EXPECT_EQ(wrong, 0);
  LocalConsistencyOptions off;
  off.max_residual = 0;
  EXPECT_TRUE(GuidedMatches(s.xy_a, xy_b, given, desc_a.data(), desc_b.data(), dim, off, 0.6f).empty());
  EXPECT_THROW(GuidedMatches(s.xy_a, xy_b, {{0, 1 << 20}}, desc_a.data(), desc_b.data(), dim, ThreePixels(), 0.6f),
               std::invalid_argument);
  // Threads split the A keypoints; the proposals and their one-to-one resolution are the same.
  LocalConsistencyOptions threaded = ThreePixels();
  threaded.num_threads = 3;
  const std::vector<GuidedMatch> guided_threaded =
      GuidedMatches(s.xy_a, xy_b, given, desc_a.data(), desc_b.data(), dim, threaded, 0.6f);
  ASSERT_EQ(guided_threaded.size(), guided.size());
  for (size_t k = 0; k < guided.size(); ++k) {
    EXPECT_EQ(guided_threaded[k].idx_a, guided[k].idx_a);
    EXPECT_EQ(guided_threaded[k].idx_b, guided[k].idx_b);
    EXPECT_EQ(guided_threaded[k].similarity, guided[k].similarity);
  }
}

}  // namespace
}  // namespace superncn
