// Capture conditions (the domains the trainer's domain classifier predicts): real ones from capture times and
// synthetic ones applied to photos (examples/synthetic_conditions.h). No OpenCV and no libtorch: shared by the
// libtorch-only trainer, the OpenCV data pipeline and the evaluation.
#pragma once

#include <string>

namespace superncn {

enum class Domain : int { kDay = 0, kTwilight = 1, kNight = 2, kFog = 3, kSnow = 4 };
constexpr int kNumDomains = 5;
std::string DomainName(Domain d);

// Domain of a webcam image from its file name (YYYYMMDD_HHMMSS or YYYY_MMDD_HHMM0): by hour of day.
// Returns false when the name carries no time.
bool DomainFromCaptureTime(const std::string& file_name, Domain* domain);

}  // namespace superncn
