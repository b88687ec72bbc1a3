// Tracks of keypoints across images from pairwise matches (union-find), the input of the keypoint refinement.
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace superncn {

struct Observation {
  int image = 0;
  int keypoint = 0;
  bool operator==(const Observation& o) const { return image == o.image && keypoint == o.keypoint; }
};

struct PairKeypointMatches {
  int image_a = 0, image_b = 0;
  std::vector<std::pair<uint32_t, uint32_t>> matches;  // keypoint indices in image_a and image_b
};

struct Track {
  std::vector<Observation> observations;  // sorted by (image, keypoint)
  // Index into observations of the one that stays fixed: one in a fixed image if there is any, then the most matched
  // (ties: the highest keypoint score, then the first), so that a track's best-supported observation anchors the
  // others.
  int reference = 0;
};

// The connected components with >= 2 keypoints of the graph whose nodes are keypoints and whose edges are the
// matches. num_keypoints[i] and scores[i] ([num_keypoints[i]]) per image; fixed_images[i] (empty: none) marks images
// whose keypoints must not move (they anchor the tracks). Throws std::invalid_argument when an index is out of
// range. Deterministic: tracks ordered by their first observation.
std::vector<Track> BuildTracks(const std::vector<int>& num_keypoints, const std::vector<std::vector<float>>& scores,
                               const std::vector<PairKeypointMatches>& pairs,
                               const std::vector<bool>& fixed_images = {});

}  // namespace superncn
