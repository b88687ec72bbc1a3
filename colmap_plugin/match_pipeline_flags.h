// The flags of superncn_colmap_match, registered once: the command and the Python module's match_collection parse
// the same names, help texts and defaults.
#pragma once

#include <CLI/CLI.hpp>

#include "colmap_plugin/match_pipeline.h"

namespace superncn {

// Adds every MatchPipelineOptions flag (the importer's, the pipeline's and the matcher's) to `app`, writing into
// `options`.
void AddMatchPipelineFlags(CLI::App* app, MatchPipelineOptions* options);

}  // namespace superncn
