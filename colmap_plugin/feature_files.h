// The files between the pipeline's stages, in hloc's HDF5 layout so that hloc and pycolmap users read them as they
// are (formats/hloc_h5_format.h has the layout and its pixel convention):
//  - features: a group per image with hloc's `keypoints` [N, 2] (pixel centres at integers), `scores` [N],
//    `descriptors` [D, N] (the merge descriptors) and `image_size` (w, h), plus what NC and the merge need:
//    `superncn_descriptors_16` [C, H/16, W/16] (float32), `superncn_network_xy` [N, 2], `superncn_cells` [N] and
//    `superncn_network_size` (w, h). With SIFT's keypoints (sift_max_features), `keypoints` and `scores` hold the
//    network's N keypoints then SIFT's M, the superncn_ datasets the first N (the merge descriptors as
//    `superncn_merge_descriptors` [D, N] instead of hloc's `descriptors`, which would describe all N + M), and
//    `superncn_sift_descriptors` [M, 128] (uint8 RootSIFT) the rest: matches index the one list, as COLMAP's do.
//    With refinement, `superncn_refinement_features` [N, C] (float32) holds the encoder's dense features at the
//    network's keypoints and `superncn_refinement_stride` [1] their map's stride (refinement/featuremetric.h); and
//    the windows of that map around them, which the refine stage reads instead of the map (KeypointPatches):
//    `superncn_refinement_patches` [N, h, w, C] (float16), `superncn_refinement_patch_origins` [N, 2] (int32: the
//    map cell, column and row, of each window's top-left corner) and `superncn_refinement_patch_max_shift` [1].
//  - refined features: the keypoints alone (hloc's `keypoints`, `scores`, the superncn_ positions and sizes) and
//    the features at the keypoints the refinement moved (MovedKeypointFeatures): `superncn_refinement_stride` [1],
//    `superncn_moved_keypoints` [M] (int64) and `superncn_moved_features` [M, C] (float32; both absent when none).
//  - matches: a group `<name0>/<name1>` ('/' in names -> '-') with `matches0` [N0] (int32, -1: unmatched) and
//    `matching_scores0` [N0].
// Each file is stamped (root attributes) with the model and the options that made it; opening it with another
// stamp is refused, so a rerun never mixes two models' keypoints. Every image or pair is written by opening,
// writing and closing the file (through a rollback journal, formats/h5_journal.h), and marked complete last: a
// killed run leaves a file the next run opens as it was at its last close, and goes on.
#pragma once

#include <set>
#include <string>
#include <utility>
#include <vector>

#include "matcher/superncn_matcher.h"
#include "refinement/featuremetric.h"

namespace superncn {

struct FileStamp {
  std::string model;    // SuperNCNMatcher::ModelFingerprint()
  std::string options;  // SuperNCNMatcherOptions::ExtractionStamp() or MatchingStamp()
};

// The stamp a features or matches file carries (for tools that open any file); throws InputFileError when absent.
FileStamp ReadFileStamp(const std::string& path);

class FeaturesFile {
 public:
  // Opens `path`; a missing one is created at the first Write (writable: a stage refused before writing leaves no
  // file) or refused (read-only). Throws InputFileError naming the file when it is not HDF5 or carries another stamp
  // (and the first line that differs).
  FeaturesFile(std::string path, FileStamp stamp, bool writable);

  const std::string& path() const { return path_; }
  bool Contains(const std::string& name) const { return names_.count(name) > 0; }
  const std::set<std::string>& names() const { return names_; }
  // mask: what identifies the mask the keypoints were picked under ("": not recorded); keypoint_features: the dense
  // features at the network's keypoints (empty: none), for the refine stage's references; patches: the map's windows
  // around them at the same stride (empty: none), for the refine stage's solve.
  void Write(const std::string& name, const FeatureArrays& features, const std::string& mask = "",
             const KeypointFeatures& keypoint_features = {}, const KeypointPatches& patches = {});
  // What an image's entry was extracted from: the image's size and the `mask` it was written with ("" when none
  // was recorded, as in files from before 2026-12-23). Throws InputFileError naming the entry when unreadable.
  struct Origin {
    int width = 0, height = 0;
    std::string mask;
  };
  Origin ReadOrigin(const std::string& name) const;
  // The keypoints alone (keypoints, scores, the network's positions and cells, the image and network sizes): a
  // refined file's entry, which the import and the refine stage read; the maps and descriptors stay in the features
  // file, so the refined file is not a second copy of it.
  // moved: the refinement's features at the keypoints it moved (unrecorded: none written).
  void WriteKeypoints(const std::string& name, const FeatureArrays& features, const MovedKeypointFeatures& moved = {});
  // Throws InputFileError naming the file and the image when it is absent, holds the keypoints alone
  // (WriteKeypoints) or its datasets disagree.
  FeatureArrays Read(const std::string& name) const;
  // The keypoints alone of any entry (FeatureArrays' maps and descriptors left empty); throws as Read.
  FeatureArrays ReadKeypoints(const std::string& name) const;
  // The dense features Write stored at the entry's network keypoints (empty when none were); throws as Read.
  KeypointFeatures ReadKeypointFeatures(const std::string& name) const;
  // The windows Write stored around the entry's network keypoints (empty when none were); throws as Read.
  KeypointPatches ReadKeypointPatches(const std::string& name) const;
  // What WriteKeypoints stored of the moved keypoints' features (unrecorded when nothing was); throws as Read.
  MovedKeypointFeatures ReadMovedKeypointFeatures(const std::string& name) const;
  // Only the 1/16 descriptor map [C, H/16, W/16] (retrieval needs no more): values, and the shape in `dims`.
  std::vector<float> ReadDescriptorMap(const std::string& name, std::vector<int>* dims) const;

 private:
  std::string path_;
  FileStamp stamp_;              // what a new file is stamped with
  std::set<std::string> names_;  // complete images
};

class MatchesFile {
 public:
  // As FeaturesFile's.
  MatchesFile(std::string path, FileStamp stamp, bool writable);

  const std::string& path() const { return path_; }
  // Either order.
  bool Contains(const std::string& name0, const std::string& name1) const;
  // matches index name0's keypoints (num_keypoints0 of them) into name1's.
  void Write(const std::string& name0, const std::string& name1, int num_keypoints0, const MatchedKeypoints& matches);

 private:
  std::string path_;
  FileStamp stamp_;
  std::set<std::string> pair_keys_;  // complete pairs, by hloc's key "<name0>/<name1>" ('/' in names -> '-')
};

}  // namespace superncn
