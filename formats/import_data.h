// Features and matches of external tools, in memory, before anything touches a database.
#pragma once

#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "colmap_db/types.h"
#include "util/input_error.h"

namespace superncn {

// A file the user gave (features, matches, stage files, lists) that cannot be read as it must: the message names
// the file and the line or key.
class InputFileError : public InputError {
 public:
  using InputError::InputError;
};

struct ImageFeatures {
  Keypoints keypoints;      // COLMAP convention: (0,0) is the top-left corner of the image
  Descriptors descriptors;  // rows == 0 when the format carries none
  std::string source;       // file (and key) the features came from, for error messages
};

struct PairMatches {
  std::string name1;
  std::string name2;
  FeatureMatches matches;    // idx1 into name1's keypoints, idx2 into name2's
  std::string source;        // file and line or key, for error messages
  int first_match_line = 0;  // text formats: line of matches[0] in `source_file` (0: not line based)
  std::string source_file;   // text formats: the file, so an error can name the line of one match
  // Where match i came from: "file:line" for text formats, else the source.
  std::string MatchLocation(size_t i) const {
    return first_match_line > 0 ? source_file + ":" + std::to_string(first_match_line + i) : source;
  }
};

struct ImportData {
  std::map<std::string, ImageFeatures> features;  // by image name
  std::vector<PairMatches> pairs;
};

// Checks what every format must satisfy: finite keypoints, known image names, indices in range, one-to-one
// matches, no self pairs, no pair listed twice (in either order). Throws InputFileError naming the source.
void ValidateImportData(const ImportData& data);

}  // namespace superncn
