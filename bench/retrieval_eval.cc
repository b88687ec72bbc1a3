#include "bench/retrieval_eval.h"

#include <algorithm>
#include <map>
#include <stdexcept>

namespace superncn {

std::string SceneOfPooledName(const std::string& name) {
  const size_t sep = name.find("__");
  return sep == std::string::npos ? name : name.substr(0, sep);
}

LabelRetrievalScores ScoreByLabels(const std::vector<std::vector<int>>& neighbours,
                                   const std::vector<std::string>& labels) {
  if (neighbours.size() != labels.size()) throw std::invalid_argument("ScoreByLabels: one label per image");
  std::map<std::string, int> scene_size;
  for (const auto& l : labels) ++scene_size[l];
  LabelRetrievalScores s;
  for (size_t q = 0; q < labels.size(); ++q) {
    const int relevant = scene_size[labels[q]] - 1;
    if (relevant <= 0) continue;  // a distractor: no query of its own
    int hits = 0, hits_at_5 = 0;
    double ap = 0;
    for (size_t rank = 0; rank < neighbours[q].size(); ++rank) {
      if (labels[neighbours[q][rank]] != labels[q]) continue;
      ++hits;
      ap += static_cast<double>(hits) / (rank + 1);
      if (rank < 5) ++hits_at_5;
    }
    s.mean_average_precision += ap / relevant;
    s.precision_at_5 += static_cast<double>(hits_at_5) / std::min(5, relevant);
    ++s.num_queries;
  }
  if (s.num_queries > 0) {
    s.mean_average_precision /= s.num_queries;
    s.precision_at_5 /= s.num_queries;
  }
  return s;
}

double PairRecall(const std::set<std::pair<int, int>>& verified, const std::set<std::pair<int, int>>& pairs) {
  if (verified.empty()) return 0;
  int found = 0;
  for (const auto& p : verified) found += pairs.count(p) > 0;
  return static_cast<double>(found) / verified.size();
}

}  // namespace superncn
