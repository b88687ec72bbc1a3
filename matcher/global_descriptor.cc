#include "matcher/global_descriptor.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace superncn {

const ChoiceTable<GlobalPooling>& GlobalPoolingChoices() {
  static const ChoiceTable<GlobalPooling> kChoices = {
      {"mean", GlobalPooling::kMean}, {"gem", GlobalPooling::kGem}, {"max", GlobalPooling::kMax}};
  return kChoices;
}

GlobalPooling ParseGlobalPooling(const std::string& name) {
  return ParseChoice(GlobalPoolingChoices(), "retrieval pooling", name);
}

std::string GlobalPoolingName(GlobalPooling pooling) {
  return ChoiceName(GlobalPoolingChoices(), "retrieval pooling", pooling);
}

std::vector<float> GlobalDescriptor(const std::vector<float>& map, int channels, int height, int width,
                                    GlobalPooling pooling) {
  const size_t cells = static_cast<size_t>(height) * width;
  if (channels <= 0 || cells == 0 || map.size() != cells * channels) {
    throw std::invalid_argument("GlobalDescriptor: map size disagrees with [C, H, W]");
  }
  constexpr double kGemP = 3.0;
  std::vector<float> out(channels);
  for (int c = 0; c < channels; ++c) {
    const float* v = map.data() + c * cells;
    double acc = pooling == GlobalPooling::kMax ? -INFINITY : 0.0;
    for (size_t i = 0; i < cells; ++i) {
      if (pooling == GlobalPooling::kMean) acc += v[i];
      if (pooling == GlobalPooling::kGem) acc += std::pow(std::max(v[i], 0.0f), kGemP);
      if (pooling == GlobalPooling::kMax) acc = std::max<double>(acc, v[i]);
    }
    if (pooling == GlobalPooling::kMean) acc /= cells;
    if (pooling == GlobalPooling::kGem) acc = std::pow(acc / cells, 1.0 / kGemP);
    out[c] = static_cast<float>(acc);
  }
  const double norm = std::sqrt(std::inner_product(out.begin(), out.end(), out.begin(), 0.0));
  if (norm > 0) {
    for (float& x : out) x = static_cast<float>(x / norm);
  }
  return out;
}

std::vector<std::vector<int>> NearestNeighbours(const std::vector<float>& d, int n, int dim, int k) {
  if (n < 0 || dim <= 0 || d.size() != static_cast<size_t>(n) * dim) {
    throw std::invalid_argument("NearestNeighbours: descriptors disagree with [N, dim]");
  }
  if (k < 1) throw std::invalid_argument("NearestNeighbours: k must be >= 1");
  std::vector<std::vector<int>> out(n);
  std::vector<double> sim(n);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      sim[j] =
          std::inner_product(d.begin() + static_cast<size_t>(i) * dim, d.begin() + static_cast<size_t>(i + 1) * dim,
                             d.begin() + static_cast<size_t>(j) * dim, 0.0);
    }
    std::iota(order.begin(), order.end(), 0);
    order.erase(order.begin() + i);
    const int take = std::min<int>(k, static_cast<int>(order.size()));
    std::partial_sort(order.begin(), order.begin() + take, order.end(),
                      [&](int a, int b) { return sim[a] != sim[b] ? sim[a] > sim[b] : a < b; });
    out[i].assign(order.begin(), order.begin() + take);
    order.resize(n);
  }
  return out;
}

}  // namespace superncn
