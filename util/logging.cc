#include "util/logging.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace superncn {
namespace {

// The one process-wide setting of the logging facility (see the header).
std::atomic<int>& Threshold() {
  static std::atomic<int> threshold{static_cast<int>(LogLevel::kInfo)};
  return threshold;
}

std::mutex& OutputMutex() {
  static std::mutex mutex;
  return mutex;
}

}  // namespace

const ChoiceTable<LogLevel>& LogLevelChoices() {
  static const ChoiceTable<LogLevel> kChoices = {{"debug", LogLevel::kDebug},
                                                 {"info", LogLevel::kInfo},
                                                 {"warning", LogLevel::kWarning},
                                                 {"error", LogLevel::kError}};
  return kChoices;
}

void SetLogLevel(LogLevel level) { Threshold().store(static_cast<int>(level)); }

LogLevel CurrentLogLevel() { return static_cast<LogLevel>(Threshold().load()); }

bool ShouldLog(LogLevel level) { return static_cast<int>(level) >= Threshold().load(); }

LogMessage::~LogMessage() {
  if (!enabled_) return;
  std::string line = text_.str();
  if (line.empty() || line.back() != '\n') line += '\n';
  const std::lock_guard<std::mutex> lock(OutputMutex());
  std::fwrite(line.data(), 1, line.size(), stderr);
  std::fflush(stderr);
}

}  // namespace superncn
