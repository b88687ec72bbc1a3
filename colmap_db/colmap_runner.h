// Runs the real `colmap` binary: geometric verification of imported matches, mapping and model analysis.
// Knows the option names of 3.8, 3.9-3.12 and 3.13+ and always runs on the CPU. Thread-safe (holds no mutable state).
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "colmap_db/pairs.h"

namespace superncn {

struct ColmapVersion {
  int major = 0;
  int minor = 0;
  bool operator<(const ColmapVersion& o) const { return major != o.major ? major < o.major : minor < o.minor; }
  bool AtLeast(int ma, int mi) const { return !(*this < ColmapVersion{ma, mi}); }
  std::string ToString() const { return std::to_string(major) + "." + std::to_string(minor); }
};

// Parses the first line of `colmap -h` ("COLMAP 3.8 -- Structure-from-Motion ..."); throws when it is not one.
ColmapVersion ParseColmapVersion(const std::string& help_output);

struct VerificationOptions {
  // RANSAC inlier threshold in pixels.
  double max_error = 4.0;
  // Minimum number of inliers of a verified pair.
  int min_num_inliers = 15;
  // RANSAC confidence.
  double confidence = 0.999;
  // Maximum RANSAC iterations.
  int max_num_trials = 10000;
  // Minimum inlier ratio.
  double min_inlier_ratio = 0.25;
  // Threads for COLMAP (-1: all cores).
  int num_threads = -1;

  void Check() const;
};

struct MapperOptions {
  // Keep the focal length fixed (known intrinsics).
  bool refine_focal_length = true;
  // Keep the distortion fixed.
  bool refine_extra_params = true;
  // Smallest model COLMAP keeps (COLMAP's default). Dropping small models makes COLMAP retry other initial pairs
  // with their images, which usually ends in a bigger model.
  int min_model_size = 10;
  // When that keeps no model at all (COLMAP drops every model below min(min_model_size, number of images), so on a
  // collection of 10 a model of 9 is thrown away and the run fails), map again keeping models of this size (0: no
  // second run): a partial model rather than none.
  int fallback_min_model_size = 3;
  // When COLMAP's defaults keep no model, first map again registering images on this many 2D-3D inliers (COLMAP:
  // 30, set for SIFT's thousands of matches per pair; SuperNCN gives 100-800), before the smaller-model fallback
  // (0: skip). Collections that map with COLMAP's defaults are mapped exactly as COLMAP maps them.
  int relaxed_abs_pose_min_num_inliers = 15;
  // Threads for COLMAP (-1: all cores).
  int num_threads = -1;

  void Check() const;
  // Known intrinsics (the user gave camera_params) stay fixed in bundle adjustment, as COLMAP's docs advise.
  static MapperOptions ForIntrinsics(bool intrinsics_known) {
    MapperOptions o;
    o.refine_focal_length = !intrinsics_known;
    o.refine_extra_params = !intrinsics_known;
    return o;
  }
};

// The numbers of `colmap model_analyzer`.
struct ReconstructionSummary {
  std::string model_path;
  int num_cameras = 0;
  int num_images = 0;
  int num_registered_images = 0;
  int num_points = 0;
  int num_observations = 0;
  double mean_track_length = 0;
  double mean_observations_per_image = 0;
  double mean_reprojection_error = 0;
  std::string ToString() const;
};

// Parses model_analyzer's output; throws when the registered-image line is missing.
ReconstructionSummary ParseModelAnalyzerOutput(const std::string& output);

// Whether `path` is a folder holding a COLMAP model (cameras, images and points3D, binary or text).
bool IsColmapModel(const std::string& path);

// The (image_id, name) of every image of a COLMAP model's images.bin (or images.txt), read whole; throws
// std::invalid_argument naming the file when it is truncated or malformed (image_registrator would abort on it).
std::vector<std::pair<int64_t, std::string>> ReadModelImages(const std::string& model_path);

// The `colmap matches_importer` arguments that verify imported matches on the CPU, with the option names of `version`.
std::vector<std::string> VerificationArgs(const ColmapVersion& version, const std::string& database_path,
                                          const std::string& pairs_path, const VerificationOptions& options);

class ColmapRunner {
 public:
  // `colmap_path`: the binary, or "" to take $SUPERNCN_COLMAP or `colmap` from PATH. Throws when not found or
  // when its version cannot be read. `echo`: copy COLMAP's output to stderr.
  explicit ColmapRunner(const std::string& colmap_path = "", bool echo = false);

  const std::string& binary() const { return binary_; }
  const ColmapVersion& version() const { return version_; }

  // Verifies the matches of the pairs listed in pairs_path (`name1 name2` lines) that have no geometry yet.
  void VerifyMatches(const std::string& database_path, const std::string& pairs_path,
                     const VerificationOptions& options) const;
  // Runs the incremental mapper into output_path (created if needed) and returns the summary of its largest model.
  ReconstructionSummary Map(const std::string& database_path, const std::string& image_path,
                            const std::string& output_path, const MapperOptions& options) const;
  // Localisation: registers the database's images that `input_model` lacks into a copy of it in output_path
  // (`colmap image_registrator`, on options.relaxed_abs_pose_min_num_inliers inliers when > 0), then bundle-adjusts
  // that copy (`colmap bundle_adjuster`, intrinsics refined as options say). input_model is not modified.
  ReconstructionSummary Register(const std::string& database_path, const std::string& input_model,
                                 const std::string& output_path, const MapperOptions& options) const;
  ReconstructionSummary Analyze(const std::string& model_path) const;
  // COLMAP's own SIFT pipeline on the CPU (the evaluation's baseline): SIFT extraction of every image under image_path.
  // max_image_size > 0 caps the long side COLMAP extracts at (keypoints stay in original pixels).
  void ExtractSift(const std::string& database_path, const std::string& image_path, int num_threads,
                   int max_image_size = 0) const;
  // SIFT matching + verification of the pairs in pairs_path, or ("") exhaustive or sequential (with overlap).
  void MatchSift(const std::string& database_path, ImagePairing pairing, const std::string& pairs_path,
                 int sequential_overlap, int num_threads) const;
  // Writes cameras.txt, images.txt and points3D.txt of a binary model into output_path (created).
  void ExportModelText(const std::string& model_path, const std::string& output_path) const;

 private:
  // Runs colmap with the arguments; throws with the last output lines on a non-zero exit.
  std::string Run(const std::vector<std::string>& args) const;

  std::string binary_;
  ColmapVersion version_;
  bool echo_ = false;
};

// Verifies the named pairs (writes a temporary pairs file, runs COLMAP) and returns how many have inliers.
int VerifyPairs(const ColmapRunner& colmap, const std::string& database_path,
                const std::vector<std::pair<std::string, std::string>>& pairs, const VerificationOptions& options);

// Writes `name1 name2` lines for COLMAP's matches_importer.
void WritePairsFile(const std::string& path, const std::vector<std::pair<std::string, std::string>>& pairs);

// The checks that both commands writing a database (superncn_colmap_match and superncn_import, through the one
// writer, RunImport) make before their first write, so that input they would fail on later leaves the database
// untouched: the database (or its folder) can be written, and, when COLMAP will run (verify), its binary runs with a
// known version and every image name fits COLMAP's pairs list (3.8 splits its lines on spaces). Returns that runner
// (std::nullopt without verification).
std::optional<ColmapRunner> CheckBeforeFirstWrite(const std::string& database_path,
                                                  const std::vector<std::string>& image_names, bool verify,
                                                  const std::string& colmap_path);

}  // namespace superncn
