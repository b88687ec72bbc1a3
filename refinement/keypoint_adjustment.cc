#include "refinement/keypoint_adjustment.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>

namespace superncn {

void KeypointAdjustmentOptions::Check() const {
  if (!IsRefinementStride(feature_stride)) {
    throw std::invalid_argument("KeypointAdjustmentOptions::feature_stride must be 1, 2, 4 or 8");
  }
  featuremetric.Check();
}

std::string KeypointAdjustmentOptions::Stamp() const {
  if (!enabled) return "";
  std::ostringstream s;
  s << "refinement_feature_stride=" << feature_stride << "\nrefinement_max_shift=" << featuremetric.max_shift
    << "\nrefinement_loss_scale=" << featuremetric.loss_scale
    << "\nrefinement_max_iterations=" << featuremetric.max_iterations << "\n";
  return s.str();
}

bool RefinesImage(const KeypointAdjustmentInput& input, size_t image) {
  return (input.fixed_images.empty() || !input.fixed_images[image]) &&
         (input.refine_images.empty() || input.refine_images[image]);
}

namespace {

struct ToRefine {
  int keypoint, track;
};

// Per image: the tracks whose reference it holds, and the observations it must refine (with their track).
struct ImageWork {
  std::vector<std::vector<int>> references_in;
  std::vector<std::vector<ToRefine>> refine_in;
};

std::vector<int> KeypointCounts(const KeypointAdjustmentInput& input) {
  std::vector<int> num_keypoints(input.network_xy.size());
  for (size_t i = 0; i < num_keypoints.size(); ++i) {
    if (input.network_xy[i].size() % 2 != 0) {
      throw std::invalid_argument("AdjustKeypoints: image " + std::to_string(i) + " has an odd number of coordinates");
    }
    num_keypoints[i] = static_cast<int>(input.network_xy[i].size() / 2);
  }
  return num_keypoints;
}

// Each track's observations to refine (in refine_images, not fixed, not the reference) and, for the tracks that
// have any, the image of its reference.
ImageWork AssignObservations(const std::vector<Track>& tracks, const KeypointAdjustmentInput& input) {
  const size_t num_images = input.network_xy.size();
  ImageWork work;
  work.references_in.resize(num_images);
  work.refine_in.resize(num_images);
  for (size_t t = 0; t < tracks.size(); ++t) {
    const Track& track = tracks[t];
    bool refined = false;
    for (size_t o = 0; o < track.observations.size(); ++o) {
      const Observation& obs = track.observations[o];
      if (static_cast<int>(o) != track.reference && RefinesImage(input, obs.image)) {
        work.refine_in[obs.image].push_back({obs.keypoint, static_cast<int>(t)});
        refined = true;
      }
    }
    if (refined) work.references_in[track.observations[track.reference].image].push_back(static_cast<int>(t));
  }
  return work;
}

// sample(k, x, y) (the k-th of `keypoints`, at network position x, y) at those of `keypoints` whose position differs
// between `before` and `after` ([N, 2] each), in ascending keypoint order.
MovedKeypointFeatures SampleMovedKeypoints(
    int stride, const std::vector<float>& before, const std::vector<float>& after, const std::vector<int>& keypoints,
    const std::function<std::vector<float>(size_t k, double x, double y)>& sample) {
  std::vector<size_t> order(keypoints.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return keypoints[a] < keypoints[b]; });
  MovedKeypointFeatures out;
  out.stride = stride;
  for (const size_t k : order) {
    const int kp = keypoints[k];
    if (after[2 * kp] == before[2 * kp] && after[2 * kp + 1] == before[2 * kp + 1]) continue;
    out.keypoints.push_back(static_cast<uint32_t>(kp));
    const std::vector<float> f = sample(k, after[2 * kp], after[2 * kp + 1]);
    out.channels = static_cast<int>(f.size());
    out.values.insert(out.values.end(), f.begin(), f.end());
  }
  return out;
}

// Image i's stored windows around `keypoints` when patches_of gives windows covering `options`, else empty ones.
KeypointPatches StoredWindowsOf(size_t i, const std::vector<int>& keypoints, const KeypointAdjustmentInput& input,
                                const std::function<KeypointPatches(int image)>& patches_of,
                                const FeaturemetricOptions& options) {
  if (!patches_of) return {};
  KeypointPatches all = patches_of(static_cast<int>(i));
  all.Check("AdjustKeypoints: image " + std::to_string(i), all.empty() ? 0 : input.network_xy[i].size() / 2);
  if (all.empty() || all.max_shift < options.max_shift) return {};
  return SelectKeypointPatches(all, keypoints);
}

}  // namespace

std::vector<std::vector<float>> AdjustKeypoints(const KeypointAdjustmentInput& input,
                                                const std::function<DenseFeatureMap(int image)>& map_of,
                                                const FeaturemetricOptions& options, KeypointAdjustmentSummary* summary,
                                                const std::function<KeypointFeatures(int image)>& keypoint_features_of,
                                                std::vector<MovedKeypointFeatures>* moved_features,
                                                const std::function<KeypointPatches(int image)>& patches_of) {
  options.Check();
  const size_t num_images = input.network_xy.size();
  if (moved_features) moved_features->assign(num_images, MovedKeypointFeatures{});
  const std::vector<Track> tracks = BuildTracks(KeypointCounts(input), input.scores, input.pairs, input.fixed_images);
  if (!input.refine_images.empty() && input.refine_images.size() != num_images) {
    throw std::invalid_argument("AdjustKeypoints: one refine_images flag per image");
  }
  const ImageWork work = AssignObservations(tracks, input);
  const auto& references_in = work.references_in;
  const auto& refine_in = work.refine_in;
  // Pass 1: each track's reference feature, [tracks, C]; every map has the first one's C channels.
  int channels = 0;
  auto check_channels = [&](int map_channels, size_t i) {
    if (channels == 0) channels = map_channels;
    if (map_channels != channels) {
      throw std::invalid_argument("AdjustKeypoints: image " + std::to_string(i) + "'s map has " +
                                  std::to_string(map_channels) + " channels, another's " + std::to_string(channels));
    }
  };
  std::vector<float> reference_features;
  for (size_t i = 0; i < num_images; ++i) {
    if (references_in[i].empty()) continue;
    const KeypointFeatures sampled =
        keypoint_features_of ? keypoint_features_of(static_cast<int>(i)) : KeypointFeatures{};
    std::vector<int> keypoints;
    for (const int t : references_in[i]) keypoints.push_back(tracks[t].observations[tracks[t].reference].keypoint);
    KeypointPatches windows;
    DenseFeatureMap map;
    if (!sampled.empty()) {
      sampled.Check("AdjustKeypoints: image " + std::to_string(i), input.network_xy[i].size() / 2);
    } else {
      windows = StoredWindowsOf(i, keypoints, input, patches_of, options);
      if (windows.empty()) map = map_of(static_cast<int>(i));
    }
    check_channels(!sampled.empty() ? sampled.channels : !windows.empty() ? windows.channels : map.channels, i);
    reference_features.resize(tracks.size() * channels);
    for (size_t r = 0; r < keypoints.size(); ++r) {
      const int kp = keypoints[r];
      auto out = reference_features.begin() + static_cast<size_t>(references_in[i][r]) * channels;
      if (!sampled.empty()) {
        const auto begin = sampled.values.begin() + static_cast<size_t>(kp) * channels;
        std::copy(begin, begin + channels, out);
      } else {
        const double x = input.network_xy[i][2 * kp], y = input.network_xy[i][2 * kp + 1];
        const std::vector<float> f = windows.empty() ? SampleFeature(map, x, y) : SamplePatchFeature(windows, r, x, y);
        std::copy(f.begin(), f.end(), out);
      }
    }
  }
  // Pass 2: every other observation towards its track's reference.
  std::vector<std::vector<float>> refined = input.network_xy;
  KeypointAdjustmentSummary s;
  s.num_tracks = static_cast<int>(tracks.size());
  double total_shift = 0;
  for (size_t i = 0; i < num_images; ++i) {
    if (refine_in[i].empty()) continue;
    std::vector<int> keypoints;
    std::vector<float> xy, references;
    for (const ToRefine& r : refine_in[i]) {
      keypoints.push_back(r.keypoint);
      xy.push_back(input.network_xy[i][2 * r.keypoint]);
      xy.push_back(input.network_xy[i][2 * r.keypoint + 1]);
      const auto begin = reference_features.begin() + static_cast<size_t>(r.track) * channels;
      references.insert(references.end(), begin, begin + channels);
    }
    // The stored windows, or those of the map (then also what samples the moved keypoints).
    KeypointPatches windows = StoredWindowsOf(i, keypoints, input, patches_of, options);
    DenseFeatureMap map;
    if (windows.empty()) {
      map = map_of(static_cast<int>(i));
      windows = CutKeypointPatches(map, xy, options.max_shift);
    }
    check_channels(windows.channels, i);
    const std::vector<float> moved = AdjustTowardsReferences(windows, xy, references, options);
    for (size_t k = 0; k < refine_in[i].size(); ++k) {
      const int kp = refine_in[i][k].keypoint;
      refined[i][2 * kp] = moved[2 * k];
      refined[i][2 * kp + 1] = moved[2 * k + 1];
      total_shift += std::hypot(moved[2 * k] - xy[2 * k], moved[2 * k + 1] - xy[2 * k + 1]);
    }
    s.num_refined += static_cast<int>(refine_in[i].size());
    if (moved_features) {
      (*moved_features)[i] = SampleMovedKeypoints(
          windows.stride, input.network_xy[i], refined[i], keypoints, [&](size_t k, double x, double y) {
            return map.data.empty() ? SamplePatchFeature(windows, k, x, y) : SampleFeature(map, x, y);
          });
    }
  }
  s.mean_shift = s.num_refined ? total_shift / s.num_refined : 0.0;
  if (summary) *summary = s;
  return refined;
}

}  // namespace superncn
