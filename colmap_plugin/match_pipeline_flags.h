// The flags of superncn_colmap_match, registered once: the command and the Python module's match_collection parse
// the same names, help texts and defaults.
#pragma once

#include <CLI/CLI.hpp>

#include "colmap_plugin/match_pipeline.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

// Adds every MatchPipelineOptions flag (the importer's, the pipeline's and the matcher's) to `app`, writing into
// `options`.
void AddMatchPipelineFlags(CLI::App* app, MatchPipelineOptions* options);
// The keypoint refinement's flags (--refine_keypoints, --refinement_*), also used by the evaluation tools.
void AddKeypointRefinementFlags(CLI::App* app, KeypointRefinementOptions* options);

}  // namespace superncn
