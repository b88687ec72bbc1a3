// An enum's choices by name: one table per enum gives its parse and its print (and, util/choice_flag.h, its flag), so
// a typo fails with the list of valid names. No dependencies.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace superncn {

// The names of an enum's choices, in the order they are listed in help and errors.
template <typename Enum>
using ChoiceTable = std::vector<std::pair<std::string, Enum>>;

// The table's names in its order, joined by separator (for help texts and errors).
template <typename Enum>
std::string ChoiceNames(const ChoiceTable<Enum>& table, const std::string& separator) {
  std::string names;
  for (const auto& entry : table) names += (names.empty() ? "" : separator) + entry.first;
  return names;
}

// The choice named `name`; throws std::invalid_argument naming `what` and listing the valid names otherwise.
template <typename Enum>
Enum ParseChoice(const ChoiceTable<Enum>& table, const std::string& what, const std::string& name) {
  for (const auto& [n, value] : table) {
    if (n == name) return value;
  }
  throw std::invalid_argument(what + " '" + name + "': expected one of " + ChoiceNames(table, ", "));
}

// The name of `value` in table (throws std::invalid_argument for a value the table lacks: a programming error).
template <typename Enum>
std::string ChoiceName(const ChoiceTable<Enum>& table, const std::string& what, Enum value) {
  for (const auto& [n, v] : table) {
    if (v == value) return n;
  }
  throw std::invalid_argument(what + ": a value without a name");
}

}  // namespace superncn
