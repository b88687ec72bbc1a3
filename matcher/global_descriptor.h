// A global descriptor per image from the encoder's 1/16 descriptor map, for retrieval pairs (which images to
// match in a large collection), and the top-k neighbours by cosine similarity. Torch-free: plain arrays.
#pragma once

#include <string>
#include <vector>

#include "util/choices.h"

namespace superncn {

// How the cells of the descriptor map are pooled: mean, generalised mean (GeM, p = 3, of the positive part) or max.
enum class GlobalPooling { kMean, kGem, kMax };
// Its names: "mean", "gem", "max". Parse throws std::invalid_argument listing them.
const ChoiceTable<GlobalPooling>& GlobalPoolingChoices();
GlobalPooling ParseGlobalPooling(const std::string& name);
std::string GlobalPoolingName(GlobalPooling pooling);

// map: [C, H, W] row-major. Returns the pooled descriptor [C] with unit norm (all zeros for an all-zero pool).
std::vector<float> GlobalDescriptor(const std::vector<float>& map, int channels, int height, int width,
                                    GlobalPooling pooling);

// descriptors: [N, dim] unit norm. For each i, the indices of the k most similar others (fewer when N - 1 < k),
// most similar first; ties go to the lower index, so the result does not depend on anything but the input.
std::vector<std::vector<int>> NearestNeighbours(const std::vector<float>& descriptors, int n, int dim, int k);

}  // namespace superncn
