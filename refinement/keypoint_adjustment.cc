#include "refinement/keypoint_adjustment.h"

#include <cmath>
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

// `map` sampled at the keypoints whose position differs between `before` and `after` ([N, 2] each).
MovedKeypointFeatures SampleMovedKeypoints(const DenseFeatureMap& map, const std::vector<float>& before,
                                           const std::vector<float>& after) {
  MovedKeypointFeatures out;
  out.stride = map.stride;
  std::vector<float> xy;
  for (size_t k = 0; 2 * k + 1 < after.size(); ++k) {
    if (after[2 * k] == before[2 * k] && after[2 * k + 1] == before[2 * k + 1]) continue;
    out.keypoints.push_back(static_cast<uint32_t>(k));
    xy.insert(xy.end(), {after[2 * k], after[2 * k + 1]});
  }
  if (out.keypoints.empty()) return out;
  KeypointFeatures sampled = SampleKeypointFeatures(map, xy);
  out.channels = sampled.channels;
  out.values = std::move(sampled.values);
  return out;
}

}  // namespace

std::vector<std::vector<float>> AdjustKeypoints(const KeypointAdjustmentInput& input,
                                                const std::function<DenseFeatureMap(int image)>& map_of,
                                                const FeaturemetricOptions& options, KeypointAdjustmentSummary* summary,
                                                const std::function<KeypointFeatures(int image)>& keypoint_features_of,
                                                std::vector<MovedKeypointFeatures>* moved_features) {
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
    DenseFeatureMap map;
    if (!sampled.empty()) {
      sampled.Check("AdjustKeypoints: image " + std::to_string(i), input.network_xy[i].size() / 2);
    } else {
      map = map_of(static_cast<int>(i));
    }
    check_channels(sampled.empty() ? map.channels : sampled.channels, i);
    reference_features.resize(tracks.size() * channels);
    for (const int t : references_in[i]) {
      const Observation& ref = tracks[t].observations[tracks[t].reference];
      auto out = reference_features.begin() + static_cast<size_t>(t) * channels;
      if (!sampled.empty()) {
        const auto begin = sampled.values.begin() + static_cast<size_t>(ref.keypoint) * channels;
        std::copy(begin, begin + channels, out);
      } else {
        const std::vector<float> f =
            SampleFeature(map, input.network_xy[i][2 * ref.keypoint], input.network_xy[i][2 * ref.keypoint + 1]);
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
    const DenseFeatureMap map = map_of(static_cast<int>(i));
    check_channels(map.channels, i);
    std::vector<float> xy, references;
    for (const ToRefine& r : refine_in[i]) {
      xy.push_back(input.network_xy[i][2 * r.keypoint]);
      xy.push_back(input.network_xy[i][2 * r.keypoint + 1]);
      const auto begin = reference_features.begin() + static_cast<size_t>(r.track) * channels;
      references.insert(references.end(), begin, begin + channels);
    }
    const std::vector<float> moved = AdjustTowardsReferences(map, xy, references, options);
    for (size_t k = 0; k < refine_in[i].size(); ++k) {
      const int kp = refine_in[i][k].keypoint;
      refined[i][2 * kp] = moved[2 * k];
      refined[i][2 * kp + 1] = moved[2 * k + 1];
      total_shift += std::hypot(moved[2 * k] - xy[2 * k], moved[2 * k + 1] - xy[2 * k + 1]);
    }
    s.num_refined += static_cast<int>(refine_in[i].size());
    if (moved_features) (*moved_features)[i] = SampleMovedKeypoints(map, input.network_xy[i], refined[i]);
  }
  s.mean_shift = s.num_refined ? total_shift / s.num_refined : 0.0;
  if (summary) *summary = s;
  return refined;
}

}  // namespace superncn
