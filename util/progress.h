// A progress line on stderr: counts, rate and ETA, redrawn at most a few times a second; an info message
// (util/logging.h), so --quiet hides it.
#pragma once

#include <chrono>
#include <string>

namespace superncn {

class ProgressLine {
 public:
  ProgressLine(std::string what, int total);
  void Update(int done);
  // Prints the final count and the total time on its own line.
  void Finish();

 private:
  std::string what_;
  int total_;
  int done_ = 0;
  std::chrono::steady_clock::time_point start_, last_print_;
};

}  // namespace superncn
