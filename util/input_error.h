// The one family of errors in what the user gave (files, names, values in them): each message names the file and
// the problem. Option errors (a flag's value out of range, two flags that contradict) stay std::invalid_argument.
// Python raises every InputError as superncn.InputError, a ValueError, or as one of its named subclasses.
#pragma once

#include <stdexcept>

namespace superncn {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace superncn
