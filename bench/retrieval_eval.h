// How well retrieval pairs cover what matters: scene labels (train/: which images show the same place) and the
// pairs that exhaustive matching verifies (sfm/, strecha: the pairs a reconstruction uses).
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

namespace superncn {

// The scene of a pooled image name "<scene>__<file>" (the part before the first "__"; the whole name without one).
std::string SceneOfPooledName(const std::string& name);

struct LabelRetrievalScores {
  double mean_average_precision = 0;  // over queries whose scene has another image
  double precision_at_5 = 0;          // share of the top 5 from the query's scene (capped by the scene's size)
  int num_queries = 0;
};
// neighbours[i]: every other image, most similar first; labels[i]: its scene.
LabelRetrievalScores ScoreByLabels(const std::vector<std::vector<int>>& neighbours,
                                   const std::vector<std::string>& labels);

// Share of `verified` pairs (index pairs, smaller first) that `pairs` contains.
double PairRecall(const std::set<std::pair<int, int>>& verified, const std::set<std::pair<int, int>>& pairs);

}  // namespace superncn
