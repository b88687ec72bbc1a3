#include "colmap_db/pairs.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace superncn {

ImagePairNames ExhaustivePairs(const std::vector<std::string>& names) {
  ImagePairNames pairs;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = i + 1; j < names.size(); ++j) pairs.emplace_back(names[i], names[j]);
  }
  return pairs;
}

ImagePairNames SequentialPairs(const std::vector<std::string>& names, int overlap) {
  if (overlap < 1) throw std::invalid_argument("sequential_overlap must be >= 1, got " + std::to_string(overlap));
  ImagePairNames pairs;
  for (size_t i = 0; i < names.size(); ++i) {
    for (size_t j = i + 1; j < names.size() && j <= i + overlap; ++j) pairs.emplace_back(names[i], names[j]);
  }
  return pairs;
}

ImagePairNames RetrievalPairs(const std::vector<std::string>& names, const std::vector<std::vector<int>>& neighbours,
                              int sequential_overlap) {
  if (neighbours.size() != names.size()) throw std::invalid_argument("RetrievalPairs: one neighbour list per image");
  std::set<std::pair<int, int>> chosen;
  const int n = static_cast<int>(names.size());
  for (int i = 0; i < n; ++i) {
    for (const int j : neighbours[i]) {
      if (j < 0 || j >= n || j == i) throw std::invalid_argument("RetrievalPairs: neighbour index out of range");
      chosen.insert({std::min(i, j), std::max(i, j)});
    }
    for (int j = i + 1; j < n && j <= i + sequential_overlap; ++j) chosen.insert({i, j});
  }
  ImagePairNames pairs;
  for (const auto& [i, j] : chosen) pairs.emplace_back(names[i], names[j]);
  return pairs;
}

namespace {

// Collects pairs in order, each once (a pair and its reverse are one), refusing an image paired with itself and a
// name not among the known ones (none known: any name).
class PairCollector {
 public:
  explicit PairCollector(const std::vector<std::string>& known_names)
      : known_(known_names.begin(), known_names.end()) {}
  void Add(const std::string& a, const std::string& b, const std::string& where) {
    if (a == b) throw std::invalid_argument(where + ": image '" + a + "' is paired with itself");
    for (const auto& name : {a, b}) {
      if (!known_.empty() && !known_.count(name)) throw std::invalid_argument(where + ": unknown image '" + name + "'");
    }
    if (seen_.insert(a < b ? std::make_pair(a, b) : std::make_pair(b, a)).second) pairs_.emplace_back(a, b);
  }
  const ImagePairNames& pairs() const { return pairs_; }

 private:
  std::set<std::string> known_;
  std::set<std::pair<std::string, std::string>> seen_;
  ImagePairNames pairs_;
};

}  // namespace

ImagePairNames ReadPairsFile(const std::string& path, const std::vector<std::string>& known_names) {
  // A folder opens as an empty stream: it would read as no pairs and the run would match nothing.
  if (std::filesystem::is_directory(path)) throw std::invalid_argument(path + ": is a folder, not a pairs file");
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot open pairs file");
  PairCollector pairs(known_names);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    std::istringstream ss(line);
    std::string a, b, extra;
    if (!(ss >> a) || a[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    if (!(ss >> b) || (ss >> extra)) throw std::invalid_argument(where + ": expected 'name1 name2'");
    pairs.Add(a, b, where);
  }
  return pairs.pairs();
}

ImagePairNames CheckPairList(const ImagePairNames& list, const std::vector<std::string>& known_names) {
  PairCollector pairs(known_names);
  for (size_t i = 0; i < list.size(); ++i) pairs.Add(list[i].first, list[i].second, "pairs[" + std::to_string(i) + "]");
  return pairs.pairs();
}

const ChoiceTable<ImagePairing>& ImagePairingChoices() {
  static const ChoiceTable<ImagePairing> kChoices = {{"exhaustive", ImagePairing::kExhaustive},
                                                     {"sequential", ImagePairing::kSequential},
                                                     {"retrieval", ImagePairing::kRetrieval}};
  return kChoices;
}
ImagePairing ParseImagePairing(const std::string& name) {
  return ParseChoice(ImagePairingChoices(), "--pairing", name);
}

}  // namespace superncn
