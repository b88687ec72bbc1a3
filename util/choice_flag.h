// Flags whose values name an enum's choices (util/choices.h): a typo fails at parse time with the list of valid names.
// Header-only over CLI11 (header-only too).
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <string>

#include "util/choices.h"

namespace superncn {

// A flag taking one of table's names into *value; its default is *value's name. group empty: the app's default group.
template <typename Enum>
CLI::Option* AddChoiceFlag(CLI::App* app, const std::string& flag, Enum* value, const ChoiceTable<Enum>& table,
                           const std::string& help, const std::string& group = "") {
  std::map<std::string, Enum> choices(table.begin(), table.end());
  std::string default_name;
  for (const auto& [n, v] : table) {
    if (v == *value) default_name = n;
  }
  CLI::Option* option = app->add_option(flag, *value, help + " (" + ChoiceNames(table, " | ") + ")")
                            ->transform(CLI::CheckedTransformer(choices))
                            ->default_str(default_name);
  if (!group.empty()) option->group(group);
  return option;
}

}  // namespace superncn
