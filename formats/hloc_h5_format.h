// hloc's HDF5 files.
//  - features.h5: a group per image name ('/' in a name nests groups) with `keypoints` [N, 2] (float16/32, pixel
//    centres at integer coordinates: COLMAP's are +0.5), `descriptors` [D, N] (transposed), `scores` [N],
//    `image_size` (w, h).
//  - matches.h5: group `<name0 with '/' -> '-'>/<name1 with '/' -> '-'>` with `matches0` (int16/int32 [N0], index
//    into image 1's keypoints or -1) and `matching_scores0`. The key may be stored in either order.
#pragma once

#include <string>
#include <vector>

#include "formats/import_data.h"

namespace superncn {

// Reads every image of features.h5 (keypoints converted to COLMAP's convention, descriptors as float32 [N, D]) and
// every pair of matches.h5; throws InputFileError naming the file and the key. Without `with_descriptors` the
// descriptors are not read (an importer that stores none need not hold every image's in memory).
ImportData ReadHlocH5(const std::string& features_path, const std::string& matches_path, bool with_descriptors = true);
// Several files of each (shards): an image in two features files must have the same keypoints in both.
ImportData ReadHlocH5(const std::vector<std::string>& features_paths, const std::vector<std::string>& matches_paths,
                      bool with_descriptors = true);

// Writers in hloc's layout (for tests and external tools). Keypoints are given in COLMAP's convention and stored
// -0.5 as hloc does; `float16_keypoints` stores them as IEEE half floats like hloc's default.
void WriteHlocFeatures(const std::string& path, const std::vector<std::string>& names,
                       const std::vector<ImageFeatures>& features, const std::vector<std::pair<int, int>>& image_sizes,
                       bool float16_keypoints);
void WriteHlocMatches(const std::string& path, const std::vector<PairMatches>& pairs,
                      const std::vector<int>& num_keypoints_of_name1);

// A name as hloc's pair key writes it: '/' replaced by '-'.
std::string HlocKeyName(const std::string& name);
// hloc's pair key: the two HlocKeyName()s joined by '/'.
std::string HlocPairKey(const std::string& name0, const std::string& name1);

}  // namespace superncn
