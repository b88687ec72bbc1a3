// The database writer's command-line flags (database, images, cameras, verification, mapping, batches), registered
// once for superncn_import and superncn_colmap_match, so both commands name and default them alike. Groups as
// COLMAP's --help: input, cameras, verification and mapping, advanced.
#pragma once

#include <CLI/CLI.hpp>

#include "importer/importer.h"

namespace superncn {

void AddImportFlags(CLI::App* app, ImportOptions* options);

}  // namespace superncn
