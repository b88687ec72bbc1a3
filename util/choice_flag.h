// Flags whose values name an enum's choices (util/choices.h): a typo fails at parse time with the list of valid names.
// Header-only over CLI11 (header-only too).
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <string>

#include "util/choices.h"
#include "util/logging.h"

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
  // Printed as COLMAP prints choices, {a, b, c}, not as CLI11's map of names to the enum's numbers; a number is
  // refused, so every value on a command line is a name. The name becomes its number, which CLI11 casts to Enum.
  const std::string names = ChoiceNames(table, ", ");
  const CLI::Validator by_name(
      [choices, names](std::string& text) {
        const auto it = choices.find(text);
        if (it == choices.end()) return "'" + text + "' is not one of " + names;
        text = std::to_string(static_cast<long long>(it->second));
        return std::string();
      },
      "");
  CLI::Option* option =
      app->add_option(flag, *value, help)->transform(by_name)->type_name("{" + names + "}")->default_str(default_name);
  if (!group.empty()) option->group(group);
  return option;
}

// The old spelling of a renamed choice flag, kept for one release: it sets the same value and warns; --help lists it
// under "Deprecated".
template <typename Enum>
CLI::Option* AddDeprecatedChoiceAlias(CLI::App* app, const std::string& old_flag, const std::string& new_flag,
                                      Enum* value, const ChoiceTable<Enum>& table) {
  CLI::Option* option = AddChoiceFlag(app, old_flag, value, table, "The old name of " + new_flag, "Deprecated");
  option->each([old_flag, new_flag](const std::string&) {
    Log(LogLevel::kWarning) << old_flag << " is deprecated and goes in the next release: use " << new_flag;
  });
  return option;
}

}  // namespace superncn
