// The flags that the evaluation tools share, registered in one place so that each has one name and one help text.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace superncn {

// --weights: the SuperNCN checkpoint evaluated (default: the installed model).
inline CLI::Option* AddWeightsFlag(CLI::App* app, std::string* weights) {
  return app->add_option("--weights", *weights, "SuperNCN checkpoint (default: the installed model)");
}
// --weights: SuperNCN checkpoints, each evaluated (default: the installed model).
inline CLI::Option* AddWeightsFlag(CLI::App* app, std::vector<std::string>* weights) {
  return app->add_option("--weights", *weights, "SuperNCN checkpoints, each evaluated (default: the installed model)");
}
// --allow_untrained: random weights when no checkpoint is found (the tools' own tests).
inline CLI::Option* AddAllowUntrainedFlag(CLI::App* app, bool* allow_untrained) {
  return app->add_flag("--allow_untrained", *allow_untrained,
                       "Random weights when no checkpoint is found (tests only)");
}
// --num_threads: threads of the network's kernels (libtorch), for tools without the matcher's flags.
inline CLI::Option* AddThreadsFlag(CLI::App* app, int* num_threads) {
  return app->add_option("--num_threads", *num_threads, "Threads of the network's kernels (libtorch)")
      ->capture_default_str();
}

}  // namespace superncn
