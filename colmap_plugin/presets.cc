#include "colmap_plugin/presets.h"

#include <CLI/CLI.hpp>
#include <stdexcept>

#include "colmap_plugin/match_pipeline_flags.h"
#include "colmap_plugin/matcher_flags.h"
#include "util/parse_arguments.h"

namespace superncn {

std::vector<MatchPreset> MatchPresets() {
  const std::string paper_merge = "--local_consistency_px=0";
  const std::string no_sift = "--sift_max_features=0";
  const std::string sharp_map = "--keypoint_map_blur=0";
  return {
      {"default",
       "the shipped defaults: the network's matches and SIFT's in one keypoint list, keypoints in one pass",
       {}},
      {"network", "the network alone, no SIFT (the paper's method)", {no_sift}},
      {"no_lc",
       "the paper's merge: no local-consistency filter, so no guided matching (more matches, lower precision)",
       {paper_merge}},
      {"better_model",
       "per pair, the network's or SIFT's matches, whichever has the better fundamental matrix",
       {"--sift_combination=better_model"}},
      {"better_model_no_lc",
       "as better_model, with the paper's merge (no local-consistency filter)",
       {"--sift_combination=better_model", paper_merge}},
      {"no_ha",
       "the paper's keypoints: quadrant argmax, no homographic adaptation (one detector pass, not nine)",
       {"--keypoint_adaptation_warps=0", "--keypoint_nms_radius=0", sharp_map}},
      {"nms4",
       "keypoint NMS of radius 4 without homographic adaptation, unsmoothed",
       {"--keypoint_adaptation_warps=0", "--keypoint_nms_radius=4", sharp_map}},
      {"adapted",
       "the keypoint map averaged over 8 seeded warps, unsmoothed: with --weights superncn_v9.pt the earlier defaults "
       "(about 5x the extraction)",
       {"--keypoint_adaptation_warps=8", sharp_map}},
      {"one_pass",
       "the network's keypoint map in one pass, smoothed (1.5 px), no homographic adaptation (the defaults' keypoints)",
       {"--keypoint_adaptation_warps=0", "--keypoint_map_blur=1.5"}},
      {"shi_tomasi",
       "keypoints from the Shi-Tomasi teacher's map (one pass, no encoder pass for them)",
       {"--keypoint_detector=shi_tomasi", "--keypoint_adaptation_warps=0", sharp_map}},
      {"shi_tomasi_ha",
       "keypoints from the Shi-Tomasi teacher's map averaged over 8 warps (milliseconds a warp)",
       {"--keypoint_detector=shi_tomasi", "--keypoint_adaptation_warps=8", sharp_map}},
      {"net_x_st",
       "keypoints from the product of the network's and Shi-Tomasi's maps, one pass",
       {"--keypoint_detector=network_x_shi_tomasi", "--keypoint_adaptation_warps=0", sharp_map}},
      // The network's ablations: the network alone, one part changed.
      {"cell_centres",
       "NC's cell matches at the cell centres, no keypoints (coarse; no SIFT)",
       {"--keypoint_mode=cell_centres", no_sift}},
      {"coarse",
       "the merge on the 1/16 descriptors instead of the 1/8 features (no SIFT)",
       {"--merge_descriptor=coarse", no_sift}},
      {"radius0", "the merge searches the matched cell only (no SIFT)", {"--neighbour_radius=0", no_sift}},
      {"network_no_lc",
       "the network alone with the paper's merge (no SIFT, no local-consistency filter)",
       {paper_merge, no_sift}},
      {"no_nc",
       "stage 1 alone: mutual nearest neighbours and the paper's merge (SuperPoint+KNN; no SIFT)",
       {paper_merge, no_sift},
       false},
      {"no_nc_lc",
       "stage 1 alone: mutual nearest neighbours with the local-consistency filter (no SIFT)",
       {no_sift},
       false},
  };
}

MatchPreset FindMatchPreset(const std::string& name) {
  std::string names;
  for (const MatchPreset& preset : MatchPresets()) {
    if (preset.name == name) return preset;
    names += (names.empty() ? "" : ", ") + preset.name;
  }
  throw std::invalid_argument("preset '" + name + "': expected one of " + names);
}

std::string CommandPresetProblem(const std::string& name) {
  try {
    return FindMatchPreset(name).neighbourhood_consensus ? std::string()
                                                         : "preset " + name + " is an evaluation ablation";
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
}

std::string CommandPresetHelp() {
  std::string help;
  for (const MatchPreset& preset : MatchPresets()) {
    if (preset.neighbourhood_consensus) help += "\n  " + preset.name + ": " + preset.summary;
  }
  return help;
}

std::string PresetMethodName(const MatchPreset& preset) {
  return preset.name == "default" ? "superncn" : "superncn_" + preset.name;
}

MatchPreset PresetOfMethodName(const std::string& method) {
  for (const MatchPreset& preset : MatchPresets()) {
    if (PresetMethodName(preset) == method) return preset;
  }
  throw std::invalid_argument("method '" + method + "': not a SuperNCN preset (superncn or superncn_<preset>)");
}

void ApplyMatchPreset(const MatchPreset& preset, SuperNCNMatcherOptions* matcher,
                      KeypointAdjustmentOptions* refinement) {
  CLI::App app;
  AddMatcherFlags(&app, matcher);
  AddKeypointRefinementFlags(&app, refinement);
  try {
    ParseArgumentsInOrder(&app, preset.flags);
  } catch (const CLI::ParseError& e) {
    throw std::logic_error("preset " + preset.name + ": " + e.what());  // the table names a flag that is not one
  }
}

}  // namespace superncn
