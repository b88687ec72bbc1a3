#include "util/progress.h"

#include <unistd.h>

#include <cstdio>

#include "util/logging.h"

namespace superncn {

ProgressLine::ProgressLine(std::string what, int total)
    : what_(std::move(what)), total_(total), start_(std::chrono::steady_clock::now()), last_print_(start_) {}

void ProgressLine::Update(int done) {
  done_ = done;
  if (!ShouldLog(LogLevel::kInfo)) return;
  const auto now = std::chrono::steady_clock::now();
  if (done < total_ && now - last_print_ < std::chrono::milliseconds(500)) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? done / elapsed : 0;
  const double eta = rate > 0 ? (total_ - done) / rate : 0;
  std::fprintf(stderr, "%s%s: %d / %d, %.2f/s, ETA %.0f s   %s", isatty(STDERR_FILENO) ? "\r" : "", what_.c_str(), done,
               total_, rate, eta, isatty(STDERR_FILENO) ? "" : "\n");
}

void ProgressLine::Finish() {
  if (!ShouldLog(LogLevel::kInfo)) return;
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "%s%s: %d / %d done in %.1f s            \n", isatty(STDERR_FILENO) ? "\r" : "", what_.c_str(),
               done_, total_, elapsed);
}

}  // namespace superncn
