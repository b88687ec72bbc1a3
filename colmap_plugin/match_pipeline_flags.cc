#include "colmap_plugin/match_pipeline_flags.h"

#include "colmap_plugin/matcher_flags.h"
#include "colmap_plugin/presets.h"
#include "importer/import_flags.h"
#include "util/choice_flag.h"
#include "util/logging_flags.h"
#include "util/parse_arguments.h"

namespace superncn {

void AddKeypointRefinementFlags(CLI::App* app, KeypointAdjustmentOptions* o) {
  const std::string group = "Refinement";
  app->add_option("--refine_keypoints", o->enabled,
                  "Featuremetric refinement of every track's keypoints before verification (0|1)")
      ->capture_default_str()
      ->group(group);
  app->add_option(
         "--refinement_feature_stride", o->feature_stride,
         "Dense features refined on: 1 | 2 | 4 (the encoder's blocks before their pools) | 8 (the 1/8 features)")
      ->capture_default_str()
      ->group("Advanced");
  app->add_option("--refinement_max_shift", o->featuremetric.max_shift,
                  "Largest move of a refined keypoint per axis, network pixels")
      ->capture_default_str()
      ->group(group);
  app->add_option("--refinement_loss_scale", o->featuremetric.loss_scale,
                  "Cauchy loss scale on the squared feature distance")
      ->capture_default_str()
      ->group("Advanced");
  app->add_option("--refinement_max_iterations", o->featuremetric.max_iterations, "Solver iterations per keypoint")
      ->capture_default_str()
      ->group("Advanced");
  app->add_option("--refinement_threads", o->featuremetric.num_threads,
                  "Threads solving keypoints in parallel (-1: all cores)")
      ->capture_default_str()
      ->group("Advanced");
}

void AddMatchPipelineFlags(CLI::App* app, MatchPipelineOptions* o) {
  AddImportFlags(app, &o->import);
  app->add_option("--mask_path", o->mask_path,
                  "Masks: <mask_path>/<image name>.png, no keypoints where 0 (as COLMAP's ImageReader)")
      ->group("Input");
  app->add_option("--apply_exif_orientation", o->apply_exif_orientation,
                  "The network sees photos upright by their EXIF tag; keypoints stay in the stored grid (0|1)")
      ->capture_default_str()
      ->group("Input");
  const std::string pipeline = "Pipeline";
  AddChoiceFlag(app, "--stage", &o->stage, PipelineStageChoices(), "All stages, or one", pipeline);
  app->add_option("--features_path", o->features_path, "Features file (default: <database stem>.features.h5)")
      ->group(pipeline);
  app->add_option("--matches_path", o->matches_path, "Matches file (default: <database stem>.matches.h5)")
      ->group(pipeline);
  app->add_option("--refined_features_path", o->refined_features_path,
                  "Refined features file (default: <database stem>.refined.h5)")
      ->group(pipeline);
  app->add_option("--shard", o->shard,
                  "K/N: this process extracts, matches or refines every N-th image (or pair) from the K-th")
      ->group(pipeline);
  app->add_option("--pairs_path", o->pairs_path, "Pairs file ('name1 name2' lines)")->group(pipeline);
  AddChoiceFlag(app, "--pairing", &o->pairing, ImagePairingChoices(), "Pairs without --pairs_path", pipeline);
  app->add_option("--num_neighbours", o->num_neighbours, "Retrieval: most similar images paired with each image")
      ->capture_default_str()
      ->group(pipeline);
  app->add_option("--retrieval_sequential_overlap", o->retrieval_sequential_overlap,
                  "Retrieval: also pair each image with its next this many (0: off)")
      ->capture_default_str()
      ->group(pipeline);
  AddChoiceFlag(app, "--retrieval_pooling", &o->retrieval_pooling, GlobalPoolingChoices(), "Retrieval descriptor",
                "Advanced");
  app->add_option("--sequential_overlap", o->sequential_overlap, "Neighbours per image (sequential)")
      ->capture_default_str()
      ->group(pipeline);
  app->add_option("--weights", o->weights,
                  "SuperNCN checkpoint: a file or a shipped model's name, e.g. superncn_v9.pt (default: the "
                  "installed model)")
      ->group(pipeline);
  app->add_flag("--allow_untrained", o->allow_untrained, "Run with random weights when none are found (tests only)")
      ->group("Advanced");
  app->add_option("--feature_cache_size", o->feature_cache_size, "Images' features the match stage keeps in memory")
      ->capture_default_str()
      ->group("Advanced");
  app->add_option("--workers", o->workers,
                  "Images (extract) and pairs (match) at once, each on its own network with --num_threads / workers "
                  "threads")
      ->capture_default_str()
      ->group(pipeline);
  app->add_option("--preset")
      ->description("A named configuration; the flags given win over its own:" + CommandPresetHelp())
      ->type_name("TEXT")
      ->check([](const std::string& name) { return CommandPresetProblem(name); })
      ->group("Matcher");
  AddMatcherFlags(app, &o->matcher);
  AddKeypointRefinementFlags(app, &o->refinement);
  // The pipeline's alone: the evaluation tools write no features file.
  app->add_option("--refinement_patches", o->refinement.store_patches,
                  "Store the features' windows around each keypoint at extraction, so that the refine stage runs "
                  "no encoder (0: smaller features files, the encoder runs again per refined image)")
      ->capture_default_str()
      ->group("Refinement");
  AddLogLevelFlags(app, "Advanced");
}

void ParseMatchPipelineArguments(CLI::App* app, const std::vector<std::string>& arguments) {
  ParseArgumentsInOrder(app, arguments);
  if (app->count("--preset") == 0) return;
  std::vector<std::string> with_preset;
  for (const std::string& flag : FindMatchPreset(app->get_option("--preset")->as<std::string>()).flags) {
    if (app->count(flag.substr(0, flag.find('='))) == 0) with_preset.push_back(flag);
  }
  if (with_preset.empty()) return;
  with_preset.insert(with_preset.end(), arguments.begin(), arguments.end());
  ParseArgumentsInOrder(app, with_preset);  // CLI11 clears the first parse's results
}

}  // namespace superncn
