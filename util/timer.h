// Wall-clock stage timing.
#pragma once

#include <chrono>

namespace superncn {

using Clock = std::chrono::steady_clock;

// Seconds from t0 to now.
inline double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace superncn
