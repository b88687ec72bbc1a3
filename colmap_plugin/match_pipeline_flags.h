// The flags of superncn_colmap_match, registered once: the command and the Python module's match_collection parse
// the same names, help texts and defaults.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "colmap_plugin/match_pipeline.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

// Adds every MatchPipelineOptions flag (the importer's, the pipeline's and the matcher's) to `app`, writing into
// `options`, and --preset (colmap_plugin/presets.h), which ParseMatchPipelineArguments applies.
void AddMatchPipelineFlags(CLI::App* app, MatchPipelineOptions* options);
// Parses `arguments` (in order, without the program name) with the flags AddMatchPipelineFlags added to `app`; a
// --preset's flags apply where the arguments do not give the same flag. Throws CLI::ParseError as CLI::App::parse
// does (--help and an unknown preset included).
void ParseMatchPipelineArguments(CLI::App* app, const std::vector<std::string>& arguments);
// The keypoint refinement's flags (--refine_keypoints, --refinement_*), also used by the evaluation tools; the
// pipeline adds --refinement_patches (its features file's windows) itself.
void AddKeypointRefinementFlags(CLI::App* app, KeypointAdjustmentOptions* options);

}  // namespace superncn
