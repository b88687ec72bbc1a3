// Which image pairs to match: exhaustive, sequential, retrieval neighbours, or a `name1 name2` pairs file.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "util/choices.h"

namespace superncn {

using ImagePairNames = std::vector<std::pair<std::string, std::string>>;

// Which pairs are matched when there is no pairs file: all, each image with its next few, or by image retrieval.
enum class ImagePairing { kExhaustive, kSequential, kRetrieval };
// Its names: "exhaustive", "sequential", "retrieval". Parse throws std::invalid_argument listing them.
const ChoiceTable<ImagePairing>& ImagePairingChoices();
ImagePairing ParseImagePairing(const std::string& name);

// Every unordered pair, in the order of `names`.
ImagePairNames ExhaustivePairs(const std::vector<std::string>& names);
// Each image with its next `overlap` images (names in capture order, as COLMAP's sequential matcher).
ImagePairNames SequentialPairs(const std::vector<std::string>& names, int overlap);
// Each image with its retrieval neighbours (neighbours[i]: indices into names), and with its next
// `sequential_overlap` images when that is > 0; symmetric, each pair once, in the order of `names`.
ImagePairNames RetrievalPairs(const std::vector<std::string>& names, const std::vector<std::vector<int>>& neighbours,
                              int sequential_overlap);
// Reads a pairs file (`name1 name2` per line, '#' comments, blank lines ignored). Throws std::invalid_argument
// naming file and line for a malformed line, a self pair or a name not in `known_names` (when not empty).
// Duplicates (in either order) are dropped.
ImagePairNames ReadPairsFile(const std::string& path, const std::vector<std::string>& known_names);
// Pairs given in memory (the Python module's list), checked as a pairs file's lines are, each named "pairs[i]" in
// errors; duplicates (in either order) are dropped.
ImagePairNames CheckPairList(const ImagePairNames& pairs, const std::vector<std::string>& known_names);

}  // namespace superncn
