#include "formats/import_data.h"

#include <cmath>
#include <set>
#include <unordered_set>

namespace superncn {

void ValidateImportData(const ImportData& data) {
  for (const auto& [name, f] : data.features) {
    const auto& kp = f.keypoints;
    for (size_t i = 0; i < kp.data.size(); ++i) {
      if (!std::isfinite(kp.data[i])) {
        throw InputFileError(f.source + ": keypoint " + std::to_string(i / kp.cols) + " of image '" + name +
                             "' is not finite");
      }
    }
    if (f.descriptors.rows != 0 && f.descriptors.rows != kp.rows()) {
      throw InputFileError(f.source + ": image '" + name + "' has " + std::to_string(kp.rows()) + " keypoints but " +
                           std::to_string(f.descriptors.rows) + " descriptors");
    }
    for (float v : f.descriptors.data_f32) {
      if (!std::isfinite(v))
        throw InputFileError(f.source + ": image '" + name + "' has a descriptor that is not finite");
    }
  }
  std::set<std::pair<std::string, std::string>> seen_pairs;
  for (const auto& p : data.pairs) {
    const auto f1 = data.features.find(p.name1);
    const auto f2 = data.features.find(p.name2);
    if (f1 == data.features.end()) throw InputFileError(p.source + ": unknown image '" + p.name1 + "' (no features)");
    if (f2 == data.features.end()) throw InputFileError(p.source + ": unknown image '" + p.name2 + "' (no features)");
    if (p.name1 == p.name2) throw InputFileError(p.source + ": image '" + p.name1 + "' is matched with itself");
    const auto key = p.name1 < p.name2 ? std::make_pair(p.name1, p.name2) : std::make_pair(p.name2, p.name1);
    if (!seen_pairs.insert(key).second) {
      throw InputFileError(p.source + ": pair '" + p.name1 + "' '" + p.name2 + "' is listed twice");
    }
    const uint32_t n1 = f1->second.keypoints.rows();
    const uint32_t n2 = f2->second.keypoints.rows();
    std::unordered_set<uint32_t> used1, used2;
    for (size_t i = 0; i < p.matches.size(); ++i) {
      const auto& m = p.matches[i];
      if (m.idx1 >= n1 || m.idx2 >= n2) {
        throw InputFileError(p.MatchLocation(i) + ": match " + std::to_string(i) + " (" + std::to_string(m.idx1) +
                             ", " + std::to_string(m.idx2) + ") is out of range: '" + p.name1 + "' has " +
                             std::to_string(n1) + " keypoints, '" + p.name2 + "' has " + std::to_string(n2));
      }
      if (!used1.insert(m.idx1).second || !used2.insert(m.idx2).second) {
        throw InputFileError(p.MatchLocation(i) + ": match " + std::to_string(i) + " (" + std::to_string(m.idx1) +
                             ", " + std::to_string(m.idx2) +
                             ") is a duplicate correspondence: a keypoint is used twice");
      }
    }
  }
}

}  // namespace superncn
