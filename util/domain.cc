#include "util/domain.h"

#include <cctype>

namespace superncn {

std::string DomainName(Domain d) {
  switch (d) {
    case Domain::kDay:
      return "day";
    case Domain::kTwilight:
      return "twilight";
    case Domain::kNight:
      return "night";
    case Domain::kFog:
      return "fog";
    case Domain::kSnow:
      return "snow";
  }
  return "?";
}

bool DomainFromCaptureTime(const std::string& file_name, Domain* domain) {
  // Digits of the base name: YYYYMMDDHHMM... (both naming schemes give the hour at digits 8..9).
  std::string digits;
  for (char c : file_name.substr(file_name.find_last_of('/') + 1)) {
    if (c == '.') break;
    if (std::isdigit(static_cast<unsigned char>(c))) digits += c;
  }
  if (digits.size() < 10) return false;
  const int hour = std::stoi(digits.substr(8, 2));
  if (hour >= 8 && hour < 17)
    *domain = Domain::kDay;
  else if ((hour >= 6 && hour < 8) || (hour >= 17 && hour < 20))
    *domain = Domain::kTwilight;
  else
    *domain = Domain::kNight;
  return true;
}

}  // namespace superncn
