#include "colmap_plugin/matcher_flags.h"

#include "util/choice_flag.h"

namespace superncn {

void AddMatcherFlags(CLI::App* app, SuperNCNMatcherOptions* o) {
  // What users set first; the rest re-runs the ablations of the model card or tunes the filters.
  const std::string user = "Matcher";
  const std::string tuning = "Matcher: ablations and tuning";
  app->add_option("--max_image_size", o->max_image_size, "Long side the network sees")
      ->capture_default_str()
      ->group(user);
  app->add_option("--keypoint_threshold", o->keypoint_threshold, "Drop keypoints below this probability")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--min_keypoint_contrast", o->min_keypoint_contrast,
                  "No keypoints where the image's 9x9 standard deviation is below this many gray levels (0: off)")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--keypoint_subpixel", &o->keypoint_subpixel, SubpixelMethodChoices(),
                "Sub-pixel keypoint positions from the keypoint map around each maximum", tuning);
  AddDeprecatedChoiceAlias(app, "--keypoint_refinement", "--keypoint_subpixel", &o->keypoint_subpixel,
                           SubpixelMethodChoices());
  app->add_option("--keypoint_nms_radius", o->keypoint_nms_radius,
                  "Keypoints must be maxima of the keypoint map within this radius (0: quadrant argmax)")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--keypoint_detector", &o->keypoint_detector, KeypointDetectorChoices(),
                "Keypoint map: the network's, the Shi-Tomasi teacher's, or their product", user);
  app->add_option("--keypoint_adaptation_warps", o->keypoint_adaptation_warps,
                  "Average the keypoint map over this many seeded warps of the image (0: off)")
      ->capture_default_str()
      ->group(user);
  app->add_option("--keypoint_adaptation_scale", o->keypoint_adaptation_scale,
                  "Render the adaptation warps at this share of the image's sides (in (0, 1]; each costs its square)")
      ->capture_default_str()
      ->group(user);
  app->add_option("--keypoint_map_blur", o->keypoint_map_blur,
                  "Smooth the keypoint map by a Gaussian of this sigma in pixels before picking keypoints (0: off)")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--consensus", &o->consensus, ConsensusModeChoices(),
                "Neighbourhood consensus: k-NN sites or the full 4D volume", tuning);
  app->add_option("--consensus_neighbours", o->consensus_neighbours,
                  "Sparse consensus: most similar cells of the other image kept per cell")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--min_cell_score", o->min_cell_score, "Drop NC cell matches below this score")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--keypoint_mode", &o->keypoint_mode, KeypointModeChoices(),
                "Keypoints, or the coarse matches at cell centres", tuning);
  AddChoiceFlag(app, "--merge_descriptor", &o->merge_descriptor, MergeDescriptorChoices(),
                "Merge descriptor: 1/8 features or 1/16 descriptors", tuning);
  app->add_option("--neighbour_radius", o->neighbour_radius, "Cells searched around a coarse match")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--merge_max_ratio", o->merge_max_ratio, "Ratio test among a keypoint's merge candidates (1: off)")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--local_consistency_px", o->local_consistency.max_residual,
                  "Keep a keypoint match only if a local affine fit to its neighbouring matches predicts it within "
                  "this many px (0: off)")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--local_consistency_neighbours", o->local_consistency.num_neighbours,
                  "Local consistency: neighbouring matches the local affine map is fitted to")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--local_consistency_radius", o->local_consistency.radius,
                  "Local consistency: neighbours farther than this many px are not used")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--local_consistency_min_support", o->local_consistency.min_support,
                  "Local consistency: neighbours that must agree with the fitted map for it to predict")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--local_consistency_hypotheses", o->local_consistency.num_hypotheses,
                  "Local consistency: RANSAC hypotheses (affine maps from 3 neighbours) per match")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--guided_min_similarity", o->guided_min_similarity,
                  "Guided matching of unmatched keypoints by the local affine map: minimum descriptor similarity "
                  "(> 1: off)")
      ->capture_default_str()
      ->group(tuning);
  app->add_option("--sift_max_features", o->sift_max_features,
                  "Also SIFT keypoints, up to this many per image, matched by mutual nearest neighbour and ratio, in "
                  "the same keypoint list after the network's (0: off)")
      ->capture_default_str()
      ->group(user);
  app->add_option("--sift_max_ratio", o->sift_max_ratio, "Lowe's ratio of the SIFT matches")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--sift_combination", &o->sift_combination, SiftCombinationChoices(),
                "SIFT's matches with the network's: both, or per pair the set with the better fundamental matrix",
                user);
  app->add_option("--sift_combination_max_error", o->sift_combination_max_error,
                  "better_model: inlier distance from the epipolar line, original pixels")
      ->capture_default_str()
      ->group(tuning);
  AddChoiceFlag(app, "--descriptor_precision", &o->descriptor_precision, DescriptorPrecisionChoices(),
                "Descriptors rounded to half precision (the features file in half the bytes) or kept in float32",
                tuning);
  app->add_option("--num_threads", o->num_threads, "Threads of the network's kernels (libtorch; -1: all cores)")
      ->capture_default_str()
      ->group(user);
  app->add_option("--device", o->device, "cpu | cuda")->capture_default_str()->group(user);
}

}  // namespace superncn
