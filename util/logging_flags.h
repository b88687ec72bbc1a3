// The commands' --log_level and --quiet flags, which set the process-wide level of util/logging.h as they are parsed.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "util/logging.h"

namespace superncn {

inline void AddLogLevelFlags(CLI::App* app, const std::string& group = "Output") {
  app->add_option_function<std::string>(
         "--log_level",
         [](const std::string& name) { SetLogLevel(ParseChoice(LogLevelChoices(), "--log_level", name)); },
         "Messages below this level are not shown (" + ChoiceNames(LogLevelChoices(), " | ") + "; default info)")
      ->check([](const std::string& name) {
        try {
          ParseChoice(LogLevelChoices(), "--log_level", name);
          return std::string();
        } catch (const std::invalid_argument& e) {
          return std::string(e.what());
        }
      })
      ->group(group);
  app->add_flag_callback(
         "--quiet", [] { SetLogLevel(LogLevel::kWarning); }, "Warnings and errors only (--log_level warning)")
      ->group(group);
}

}  // namespace superncn
