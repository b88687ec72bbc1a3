// Command-line arguments given as a vector, in the order they are typed. CLI11's vector parse takes them last-first
// (it pops from the back); the match command, its presets and the Python module all hold them first-first.
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace superncn {

// Parses `arguments` (as typed, without the program name) with app's flags. Throws CLI::ParseError, as
// CLI::App::parse does.
inline void ParseArgumentsInOrder(CLI::App* app, const std::vector<std::string>& arguments) {
  std::vector<std::string> reversed(arguments.rbegin(), arguments.rend());
  app->parse(reversed);
}

}  // namespace superncn
