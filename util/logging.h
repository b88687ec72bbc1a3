// Levelled messages on stderr, one whole line per message (safe across threads). The level is process-wide, as
// glog's and COLMAP's are: the commands set it once from --log_level / --quiet (util/logging_flags.h). No
// dependencies, so every build (the libtorch-only GPU trainer included) has it.
//   Log(LogLevel::kInfo) << "stage 1: " << n << " photos";
#pragma once

#include <sstream>
#include <string>

#include "util/choices.h"

namespace superncn {

// kInfo: what a run is doing (progress, stage summaries); kWarning: what the user should know (a fallback taken, data
// not stored); kError: failures the command reports besides its exit status.
enum class LogLevel { kDebug, kInfo, kWarning, kError };
// Its names: "debug", "info", "warning", "error". Parse throws std::invalid_argument listing them.
const ChoiceTable<LogLevel>& LogLevelChoices();

// Messages below this level are dropped (default: kInfo).
void SetLogLevel(LogLevel level);
LogLevel CurrentLogLevel();
bool ShouldLog(LogLevel level);

// One message: collects what is streamed into it and writes it as one line (a newline appended when missing) when
// it goes out of scope, if its level is enabled.
class LogMessage {
 public:
  explicit LogMessage(LogLevel level) : enabled_(ShouldLog(level)) {}
  LogMessage(const LogMessage&) = delete;
  LogMessage& operator=(const LogMessage&) = delete;
  ~LogMessage();
  template <typename T>
  LogMessage& operator<<(const T& value) {
    if (enabled_) text_ << value;
    return *this;
  }

 private:
  bool enabled_;
  std::ostringstream text_;
};

inline LogMessage Log(LogLevel level) { return LogMessage(level); }

}  // namespace superncn
