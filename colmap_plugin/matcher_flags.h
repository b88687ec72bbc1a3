// The matcher's command-line flags, registered in one place for every executable that runs SuperNCNMatcher
// (superncn_colmap_match, the evaluation tools), so a flag has one name, one help text and the options' default.
#pragma once

#include <CLI/CLI.hpp>

#include "matcher/superncn_matcher.h"

namespace superncn {

// Adds the SuperNCNMatcherOptions flags (--max_image_size ... --device) to `app`, writing into `options`.
void AddMatcherFlags(CLI::App* app, SuperNCNMatcherOptions* options);

}  // namespace superncn
