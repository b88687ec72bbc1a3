// superncn_colmap_match: SuperNCN keypoints and matches into a COLMAP database, COLMAP verification, mapping.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "colmap_plugin/match_pipeline.h"
#include "matcher/command_main.h"
#include "matcher/matcher_flags.h"

namespace superncn {

int RunMatchCommand(int argc, char** argv) {
  MatchPipelineOptions o;
  CLI::App app{"Match images with SuperNCN into a COLMAP database, verify with COLMAP, optionally reconstruct."};
  app.add_option("--database_path", o.database_path, "COLMAP database (created when missing)")->required();
  app.add_option("--image_path", o.image_path, "Image folder")->required();
  app.add_option("--image_list_path", o.image_list_path, "Only these images (one name per line)");
  app.add_option("--pairs_path", o.pairs_path, "Pairs file ('name1 name2' lines)");
  app.add_option("--pairing", o.pairing, "exhaustive | sequential (without --pairs_path)")->capture_default_str();
  app.add_option("--sequential_overlap", o.sequential_overlap, "Neighbours per image (sequential)")->capture_default_str();
  app.add_option("--weights", o.weights, "SuperNCN checkpoint (default: the installed model)");
  app.add_flag("--allow_untrained", o.allow_untrained, "Run with random weights when none are found (tests only)");
  AddMatcherFlags(&app, &o.matcher);
  app.add_option("--colmap_threads", o.colmap_threads,
                 "Threads of COLMAP's verification and mapper (1: reproducible results; -1: all cores)")->capture_default_str();
  app.add_option("--camera_model", o.camera.camera_model, "COLMAP camera model of new cameras")->capture_default_str();
  app.add_option("--single_camera", o.camera.single_camera, "One camera for all new images (0|1)");
  app.add_option("--camera_params", o.camera.camera_params, "Intrinsics, comma separated");
  app.add_flag("--skip_verification", o.skip_verification, "Do not run COLMAP's verification");
  app.add_flag("--reconstruct", o.reconstruct, "Run colmap mapper after verification");
  app.add_option("--output_path", o.output_path, "Mapper output folder");
  app.add_flag("--overwrite", o.overwrite, "Replace keypoints and matches already in the database");
  app.add_option("--image_batch_size", o.image_batch_size, "Images per committed transaction")->capture_default_str();
  app.add_option("--pair_batch_size", o.pair_batch_size, "Pairs per committed transaction")->capture_default_str();
  app.add_option("--colmap_path", o.colmap_path, "colmap binary (default: from PATH)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::cout << RunMatchPipeline(o).ToString();
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunMatchCommand); }
