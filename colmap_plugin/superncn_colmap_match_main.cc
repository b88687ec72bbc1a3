// superncn_colmap_match: SuperNCN keypoints and matches into a COLMAP database, COLMAP verification, mapping.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "colmap_plugin/match_pipeline_flags.h"
#include "util/command_main.h"

namespace superncn {

int RunMatchCommand(int argc, char** argv) {
  MatchPipelineOptions o;
  CLI::App app{
      "Match images with SuperNCN into a COLMAP database, verify with COLMAP, optionally reconstruct.\n"
      "Stages, as they run: extract (the features file) -> match (the matches file) -> refine (the refined\n"
      "features file; --refine_keypoints 0 skips it) -> import (the database, then COLMAP's verification and,\n"
      "with --reconstruct, its mapper); each runs alone with --stage."};
  AddMatchPipelineFlags(&app, &o);
  app.name(argv[0]);
  try {
    ParseMatchPipelineArguments(&app, std::vector<std::string>(argv + 1, argv + argc));
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::cout << RunMatchPipeline(o).ToString();
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunMatchCommand); }
