#include "refinement/tracks.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>

namespace superncn {
namespace {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), size_t{0}); }
  size_t Find(size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];  // path halving
      x = parent_[x];
    }
    return x;
  }
  // The smaller root becomes the parent, so a component's root is its first node.
  void Union(size_t a, size_t b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (b < a) std::swap(a, b);
    parent_[b] = a;
  }

 private:
  std::vector<size_t> parent_;
};

}  // namespace

std::vector<Track> BuildTracks(const std::vector<int>& num_keypoints, const std::vector<std::vector<float>>& scores,
                               const std::vector<PairKeypointMatches>& pairs, const std::vector<bool>& fixed_images) {
  if (scores.size() != num_keypoints.size()) throw std::invalid_argument("BuildTracks: one score list per image");
  if (!fixed_images.empty() && fixed_images.size() != num_keypoints.size()) {
    throw std::invalid_argument("BuildTracks: one fixed flag per image");
  }
  auto is_fixed = [&](size_t image) { return !fixed_images.empty() && fixed_images[image]; };
  std::vector<size_t> first(num_keypoints.size() + 1, 0);  // node of each image's keypoint 0
  for (size_t i = 0; i < num_keypoints.size(); ++i) {
    if (num_keypoints[i] < 0 || scores[i].size() != static_cast<size_t>(num_keypoints[i])) {
      throw std::invalid_argument("BuildTracks: image " + std::to_string(i) + " has " +
                                  std::to_string(scores[i].size()) + " scores for " + std::to_string(num_keypoints[i]) +
                                  " keypoints");
    }
    first[i + 1] = first[i] + num_keypoints[i];
  }
  UnionFind components(first.back());
  std::vector<int> degree(first.back(), 0);
  for (const auto& p : pairs) {
    const int n = static_cast<int>(num_keypoints.size());
    if (p.image_a < 0 || p.image_a >= n || p.image_b < 0 || p.image_b >= n) {
      throw std::invalid_argument("BuildTracks: pair of images " + std::to_string(p.image_a) + ", " +
                                  std::to_string(p.image_b) + " out of range");
    }
    for (const auto& [ka, kb] : p.matches) {
      if (ka >= static_cast<uint32_t>(num_keypoints[p.image_a]) ||
          kb >= static_cast<uint32_t>(num_keypoints[p.image_b])) {
        throw std::invalid_argument("BuildTracks: match " + std::to_string(ka) + " -> " + std::to_string(kb) +
                                    " out of range in pair " + std::to_string(p.image_a) + ", " +
                                    std::to_string(p.image_b));
      }
      const size_t a = first[p.image_a] + ka, b = first[p.image_b] + kb;
      components.Union(a, b);
      ++degree[a];
      ++degree[b];
    }
  }
  // Nodes are numbered by (image, keypoint), so walking them in order gives sorted observations and tracks ordered
  // by their first observation.
  std::vector<int> track_of(first.back(), -1);
  std::vector<Track> tracks;
  size_t image = 0;
  for (size_t node = 0; node < first.back(); ++node) {
    while (node >= first[image + 1]) ++image;
    if (degree[node] == 0) continue;
    const size_t root = components.Find(node);
    if (track_of[root] < 0) {
      track_of[root] = static_cast<int>(tracks.size());
      tracks.emplace_back();
    }
    Track& t = tracks[track_of[root]];
    const int keypoint = static_cast<int>(node - first[image]);
    t.observations.push_back({static_cast<int>(image), keypoint});
    const Observation& best = t.observations[t.reference];
    const size_t best_node = first[best.image] + best.keypoint;
    const bool fixed = is_fixed(image), best_fixed = is_fixed(best.image);
    if ((fixed && !best_fixed) ||
        (fixed == best_fixed &&
         (degree[node] > degree[best_node] ||
          (degree[node] == degree[best_node] && scores[image][keypoint] > scores[best.image][best.keypoint])))) {
      t.reference = static_cast<int>(t.observations.size()) - 1;
    }
  }
  return tracks;
}

}  // namespace superncn
