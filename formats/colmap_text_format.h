// COLMAP's text formats.
//  - Per-image keypoints (feature_importer): `<keypoints_dir>/<image name>.txt`, header `N D`, then N lines
//    `x y scale orientation d_1 .. d_D` (D may be 0; descriptors are integers in [0, 255]). x, y in COLMAP's
//    convention ((0,0) = top-left corner).
//  - Match lists (matches_importer --match_type raw): a `name1 name2` line, one `idx1 idx2` line per match, a blank
//  line.
#pragma once

#include <string>
#include <vector>

#include "formats/import_data.h"

namespace superncn {

// Reads one keypoint file; throws InputFileError naming file and line.
ImageFeatures ReadColmapTextFeatures(const std::string& path);
// Reads a match list; throws InputFileError naming file and line.
std::vector<PairMatches> ReadColmapTextMatches(const std::string& path);
// Reads `<keypoints_dir>/<name>.txt` for every name and the match list.
ImportData ReadColmapText(const std::string& keypoints_dir, const std::vector<std::string>& image_names,
                          const std::string& matches_path);
// Image names that have a keypoint file under keypoints_dir (recursively; "a/b.jpg.txt" -> "a/b.jpg").
std::vector<std::string> ListColmapTextFeatureNames(const std::string& keypoints_dir);

// Writers (for external tools, tests and the example). Keypoints need 2 or 4 columns; scale 1, orientation 0
// are written for 2.
void WriteColmapTextFeatures(const std::string& path, const ImageFeatures& features);
void WriteColmapTextMatches(const std::string& path, const std::vector<PairMatches>& pairs);

}  // namespace superncn
