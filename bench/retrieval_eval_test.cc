#include "bench/retrieval_eval.h"

#include <gtest/gtest.h>

namespace superncn {
namespace {

TEST(RetrievalEval, ScoresRankingsAgainstSceneLabels) {
  EXPECT_EQ(SceneOfPooledName("castle__0005.jpg"), "castle");
  EXPECT_EQ(SceneOfPooledName("plain.jpg"), "plain.jpg");
  // Scenes a = {0, 1, 2}, b = {3}: image 3 is a distractor and no query.
  const std::vector<std::string> labels = {"a", "a", "a", "b"};
  const std::vector<std::vector<int>> neighbours = {{1, 2, 3}, {3, 0, 2}, {0, 1, 3}, {0, 1, 2}};
  const LabelRetrievalScores s = ScoreByLabels(neighbours, labels);
  EXPECT_EQ(s.num_queries, 3);
  // AP: query 0 = 1, query 1 = (1/2 + 2/3) / 2, query 2 = 1.
  EXPECT_NEAR(s.mean_average_precision, (1 + (0.5 + 2.0 / 3) / 2 + 1) / 3, 1e-12);
  EXPECT_NEAR(s.precision_at_5, 1.0, 1e-12);  // every relevant image is within the first 5
  EXPECT_NEAR(PairRecall({{0, 1}, {1, 2}}, {{0, 1}, {0, 3}}), 0.5, 1e-12);
}

}  // namespace
}  // namespace superncn
