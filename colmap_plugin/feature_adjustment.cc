#include "colmap_plugin/feature_adjustment.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace superncn {
namespace {

// `d` as refinement's map, checked to cover the network grid of `t` at `stride`; `where` names the image.
DenseFeatureMap RefinementMapOf(DenseFeatures d, const ResizeTransform& t, int stride, const std::string& where) {
  // The transform's network grid is the upright image's (Extract(stored, orientation)), as is the map's.
  if (d.stride != stride || d.width * d.stride != t.net_width || d.height * d.stride != t.net_height) {
    throw std::invalid_argument(where + "'s dense features (" + std::to_string(d.width) + "x" +
                                std::to_string(d.height) + ", stride " + std::to_string(d.stride) +
                                ") do not cover its network grid " + std::to_string(t.net_width) + "x" +
                                std::to_string(t.net_height));
  }
  DenseFeatureMap map;
  map.channels = d.channels;
  map.height = d.height;
  map.width = d.width;
  map.stride = d.stride;
  map.data = std::move(d.data);
  return map;
}

}  // namespace

RefinementSamples RefinementSamplesOf(DenseFeatures dense, const FeatureArrays& features,
                                      const KeypointAdjustmentOptions& options) {
  options.Check();
  DenseFeatureMap map =
      RefinementMapOf(std::move(dense), features.transform, options.feature_stride, "RefinementSamplesOf");
  RefinementSamples out;
  if (options.store_patches) {
    // The windows round to half precision as they are cut, and give the rounded map's samples: one rounding.
    out.patches = CutKeypointPatches(map, features.network_xy, options.featuremetric.max_shift);
    out.keypoint_features = SampleKeypointFeatures(out.patches, features.network_xy);
  } else {
    RoundToHalfPrecision(&map);
    out.keypoint_features = SampleKeypointFeatures(map, features.network_xy);
  }
  return out;
}

KeypointAdjustmentSummary AdjustTrackedKeypoints(
    const KeypointAdjustmentOptions& options, const std::vector<PairKeypointMatches>& pairs,
    const std::vector<int>& exif_orientation, const std::function<DenseFeatures(int image)>& dense_of,
    std::vector<FeatureArrays>* features, const std::vector<bool>& fixed_images, const std::vector<bool>& refine_images,
    const std::function<KeypointFeatures(int image)>& keypoint_features_of,
    std::vector<MovedKeypointFeatures>* moved_features, const std::function<KeypointPatches(int image)>& patches_of) {
  options.Check();
  if (exif_orientation.size() != features->size()) {
    throw std::invalid_argument("AdjustTrackedKeypoints: one EXIF orientation per image");
  }
  KeypointAdjustmentInput input;
  for (const FeatureArrays& f : *features) {
    input.network_xy.push_back(f.network_xy);
    input.scores.emplace_back(f.scores.begin(), f.scores.begin() + f.num_network_keypoints());
  }
  // The network's keypoints only: SIFT's (after them in the list) have their DoG sub-pixel positions and no
  // network position to refine.
  for (PairKeypointMatches p : pairs) {
    const auto num_images = static_cast<int>(features->size());
    if (p.image_a < 0 || p.image_b < 0 || p.image_a >= num_images || p.image_b >= num_images) {
      throw std::invalid_argument("AdjustTrackedKeypoints: a pair names an image beyond the " +
                                  std::to_string(num_images));
    }
    const auto n1 = static_cast<uint32_t>((*features)[p.image_a].num_network_keypoints());
    const auto n2 = static_cast<uint32_t>((*features)[p.image_b].num_network_keypoints());
    p.matches.erase(std::remove_if(p.matches.begin(), p.matches.end(),
                                   [&](const auto& m) { return m.first >= n1 || m.second >= n2; }),
                    p.matches.end());
    input.pairs.push_back(std::move(p));
  }
  input.fixed_images = fixed_images;
  input.refine_images = refine_images;
  auto map_of = [&](int i) {
    DenseFeatureMap map = RefinementMapOf(dense_of(i), (*features)[i].transform, options.feature_stride,
                                          "AdjustTrackedKeypoints: image " + std::to_string(i));
    RoundToHalfPrecision(&map);  // as the features file stores its windows: either gives the same refinement
    return map;
  };
  std::function<KeypointFeatures(int)> sampled_of;
  if (keypoint_features_of) {
    sampled_of = [&](int i) {
      KeypointFeatures f = keypoint_features_of(i);
      return f.stride == options.feature_stride ? f : KeypointFeatures{};  // sampled for another refinement
    };
  }
  std::function<KeypointPatches(int)> windows_of;
  if (patches_of) {
    windows_of = [&](int i) {
      KeypointPatches p = patches_of(i);
      return p.Cover(options.feature_stride, options.featuremetric.max_shift) ? p : KeypointPatches{};
    };
  }
  KeypointAdjustmentSummary summary;
  const auto refined =
      AdjustKeypoints(input, map_of, options.featuremetric, &summary, sampled_of, moved_features, windows_of);
  for (size_t i = 0; moved_features && i < features->size(); ++i) {
    // An image refined here whose map was not needed moved nothing.
    if (RefinesImage(input, i) && !(*moved_features)[i].recorded())
      (*moved_features)[i].stride = options.feature_stride;
  }
  for (size_t i = 0; i < features->size(); ++i) {
    FeatureArrays& f = (*features)[i];
    for (size_t k = 0; k + 1 < refined[i].size(); k += 2) {
      if (refined[i][k] == f.network_xy[k] && refined[i][k + 1] == f.network_xy[k + 1]) continue;
      f.network_xy[k] = refined[i][k];
      f.network_xy[k + 1] = refined[i][k + 1];
      const cv::Point2d p = NetworkToStored(f.transform, exif_orientation[i], {refined[i][k], refined[i][k + 1]});
      f.keypoints[k] = static_cast<float>(p.x);
      f.keypoints[k + 1] = static_cast<float>(p.y);
    }
  }
  return summary;
}

}  // namespace superncn
