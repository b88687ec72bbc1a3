// The stage-1 trainer's flags, registered once for `superncn_train features` and `superncn_train_packed`, so both
// take the same names, help and defaults (the options' own).
#pragma once

#include <CLI/CLI.hpp>

#include "training/stage1.h"

namespace superncn {

void AddStage1Flags(CLI::App* app, Stage1Options* options);

}  // namespace superncn
