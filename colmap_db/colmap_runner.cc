#include "colmap_db/colmap_runner.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

#include "colmap_db/database.h"
#include "util/logging.h"
#include "util/subprocess.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

std::string Num(double v) {
  std::ostringstream ss;
  ss << v;
  return ss.str();
}

}  // namespace

ColmapVersion ParseColmapVersion(const std::string& help_output) {
  static const std::regex kVersion(R"(COLMAP\s+(\d+)\.(\d+))");
  std::smatch m;
  const std::string first_line = help_output.substr(0, help_output.find('\n'));
  if (!std::regex_search(first_line, m, kVersion)) {
    throw std::runtime_error("cannot read the COLMAP version from '" + first_line + "'");
  }
  return ColmapVersion{std::stoi(m[1]), std::stoi(m[2])};
}

void VerificationOptions::Check() const {
  if (!(max_error > 0)) throw std::invalid_argument("VerificationOptions::max_error must be > 0");
  if (min_num_inliers < 1) throw std::invalid_argument("VerificationOptions::min_num_inliers must be >= 1");
  if (!(confidence > 0 && confidence < 1))
    throw std::invalid_argument("VerificationOptions::confidence must be in (0, 1)");
  if (max_num_trials < 1) throw std::invalid_argument("VerificationOptions::max_num_trials must be >= 1");
  if (!(min_inlier_ratio >= 0 && min_inlier_ratio < 1)) {
    throw std::invalid_argument("VerificationOptions::min_inlier_ratio must be in [0, 1)");
  }
}

void MapperOptions::Check() const {
  if (min_model_size < 2) throw std::invalid_argument("MapperOptions::min_model_size must be >= 2");
  if (fallback_min_model_size != 0 && (fallback_min_model_size < 2 || fallback_min_model_size >= min_model_size)) {
    throw std::invalid_argument("MapperOptions::fallback_min_model_size must be 0 or in [2, min_model_size)");
  }
  if (relaxed_abs_pose_min_num_inliers < 0) {
    throw std::invalid_argument("MapperOptions::relaxed_abs_pose_min_num_inliers must be >= 0");
  }
}

std::string ReconstructionSummary::ToString() const {
  std::ostringstream ss;
  ss << "Reconstruction " << model_path << "\n"
     << "  registered images:   " << num_registered_images << " / " << num_images << "\n"
     << "  3D points:           " << num_points << "\n"
     << "  observations:        " << num_observations << "\n"
     << "  mean track length:   " << mean_track_length << "\n"
     << "  mean reproj. error:  " << mean_reprojection_error << " px\n";
  return ss.str();
}

ReconstructionSummary ParseModelAnalyzerOutput(const std::string& output) {
  ReconstructionSummary s;
  bool found = false;
  std::istringstream in(output);
  std::string line;
  static const std::regex kLine(R"(([A-Za-z .]+):\s*([0-9.eE+-]+))");
  while (std::getline(in, line)) {
    // glog prefixes ("I1214 ... model_analyzer.cc:12] ") come before the key.
    const size_t bracket = line.find("] ");
    if (bracket != std::string::npos) line = line.substr(bracket + 2);
    std::smatch m;
    if (!std::regex_search(line, m, kLine)) continue;
    std::string key = m[1];
    while (!key.empty() && key.front() == ' ') key.erase(key.begin());
    const double v = std::stod(m[2]);
    if (key == "Cameras")
      s.num_cameras = static_cast<int>(v);
    else if (key == "Images")
      s.num_images = static_cast<int>(v);
    else if (key == "Registered images") {
      s.num_registered_images = static_cast<int>(v);
      found = true;
    } else if (key == "Points")
      s.num_points = static_cast<int>(v);
    else if (key == "Observations")
      s.num_observations = static_cast<int>(v);
    else if (key == "Mean track length")
      s.mean_track_length = v;
    else if (key == "Mean observations per image")
      s.mean_observations_per_image = v;
    else if (key == "Mean reprojection error")
      s.mean_reprojection_error = v;
  }
  if (!found) throw std::runtime_error("model_analyzer printed no 'Registered images' line:\n" + output);
  return s;
}

ColmapRunner::ColmapRunner(const std::string& colmap_path, bool echo) : echo_(echo) {
  std::string wanted = colmap_path;
  if (wanted.empty()) {
    const char* env = std::getenv("SUPERNCN_COLMAP");
    wanted = env && *env ? env : "colmap";
  }
  binary_ = FindInPath(wanted);
  if (binary_.empty()) {
    throw std::runtime_error("cannot find the colmap binary '" + wanted +
                             "' (install it: scripts/install_deps.sh, or pass its path)");
  }
  const ProcessResult help = RunProcess({binary_, "-h"});
  version_ = ParseColmapVersion(help.output);
}

std::string ColmapRunner::Run(const std::vector<std::string>& args) const {
  std::vector<std::string> argv = {binary_};
  argv.insert(argv.end(), args.begin(), args.end());
  const ProcessResult result = RunProcess(argv, echo_);
  if (result.exit_code != 0) {
    std::string cmd;
    for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + a;
    throw std::runtime_error("colmap failed (exit code " + std::to_string(result.exit_code) + "): " + cmd +
                             "\n--- last lines of its output ---\n" + result.Tail(15));
  }
  return result.output;
}

std::vector<std::string> VerificationArgs(const ColmapVersion& version, const std::string& database_path,
                                          const std::string& pairs_path, const VerificationOptions& o) {
  // 3.8: RANSAC options live under SiftMatching; 3.9-3.12: TwoViewGeometry, use_gpu stays under SiftMatching;
  // 3.13+: FeatureMatching.use_gpu.
  const std::string ransac = version.AtLeast(3, 9) ? "--TwoViewGeometry." : "--SiftMatching.";
  const std::string gpu = version.AtLeast(3, 13) ? "--FeatureMatching." : "--SiftMatching.";
  std::vector<std::string> args = {"matches_importer",
                                   "--database_path",
                                   database_path,
                                   "--match_list_path",
                                   pairs_path,
                                   "--match_type",
                                   "pairs",
                                   gpu + "use_gpu",
                                   "0",
                                   gpu + "num_threads",
                                   std::to_string(o.num_threads)};
  const std::vector<std::pair<std::string, std::string>> ransac_options = {
      {"min_num_inliers", std::to_string(o.min_num_inliers)},
      {"max_error", Num(o.max_error)},
      {"confidence", Num(o.confidence)},
      {"max_num_trials", std::to_string(o.max_num_trials)},
      {"min_inlier_ratio", Num(o.min_inlier_ratio)}};
  for (const auto& [name, value] : ransac_options) {
    args.push_back(ransac + name);
    args.push_back(value);
  }
  return args;
}

void ColmapRunner::VerifyMatches(const std::string& database_path, const std::string& pairs_path,
                                 const VerificationOptions& options) const {
  options.Check();
  Run(VerificationArgs(version_, database_path, pairs_path, options));
}

void ColmapRunner::ExtractSift(const std::string& database_path, const std::string& image_path, int num_threads,
                               int max_image_size) const {
  const std::string prefix = version_.AtLeast(3, 13) ? "--FeatureExtraction." : "--SiftExtraction.";
  std::vector<std::string> args = {"feature_extractor",
                                   "--database_path",
                                   database_path,
                                   "--image_path",
                                   image_path,
                                   prefix + "use_gpu",
                                   "0",
                                   prefix + "num_threads",
                                   std::to_string(num_threads)};
  if (max_image_size > 0) {
    args.push_back(prefix + "max_image_size");
    args.push_back(std::to_string(max_image_size));
  }
  Run(args);
}

void ColmapRunner::MatchSift(const std::string& database_path, ImagePairing pairing, const std::string& pairs_path,
                             int sequential_overlap, int num_threads) const {
  const std::string gpu = version_.AtLeast(3, 13) ? "--FeatureMatching." : "--SiftMatching.";
  std::vector<std::string> args;
  if (!pairs_path.empty()) {
    args = {"matches_importer", "--database_path", database_path, "--match_list_path",
            pairs_path,         "--match_type",    "pairs"};
  } else if (pairing == ImagePairing::kExhaustive) {
    args = {"exhaustive_matcher", "--database_path", database_path};
  } else if (pairing == ImagePairing::kSequential) {
    args = {"sequential_matcher", "--database_path", database_path, "--SequentialMatching.overlap",
            std::to_string(sequential_overlap)};
  } else {
    throw std::invalid_argument("MatchSift: COLMAP's SIFT matching has no retrieval pairing here; give a pairs file");
  }
  for (const std::string& a : {gpu + "use_gpu", std::string("0"), gpu + "num_threads", std::to_string(num_threads)}) {
    args.push_back(a);
  }
  Run(args);
}

void ColmapRunner::ExportModelText(const std::string& model_path, const std::string& output_path) const {
  fs::create_directories(output_path);
  Run({"model_converter", "--input_path", model_path, "--output_path", output_path, "--output_type", "TXT"});
}

namespace {

bool HasModel(const std::string& output_path) {
  for (const auto& entry : fs::directory_iterator(output_path)) {
    if (entry.is_directory() && fs::exists(entry.path() / "images.bin")) return true;
  }
  return false;
}

}  // namespace

bool IsColmapModel(const std::string& path) {
  for (const char* ext : {".bin", ".txt"}) {
    bool all = true;
    for (const char* part : {"cameras", "images", "points3D"})
      all = all && fs::is_regular_file(fs::path(path) / (std::string(part) + ext));
    if (all) return true;
  }
  return false;
}

namespace {

std::vector<std::pair<int64_t, std::string>> ReadModelImagesBinary(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  auto fail = [&](const std::string& what) { throw std::invalid_argument(path + ": " + what); };
  if (!in) fail("cannot read");
  const auto size = static_cast<uint64_t>(fs::file_size(path));
  auto read = [&](void* out, size_t bytes) {
    if (!in.read(static_cast<char*>(out), static_cast<std::streamsize>(bytes)))
      fail("truncated (not a whole images.bin)");
  };
  uint64_t num_images = 0;
  read(&num_images, sizeof num_images);
  // Each image takes at least 4 + 7 * 8 + 4 + 1 + 8 bytes: a count beyond the file's size is damage, not a model.
  if (num_images > size / 73)
    fail("holds " + std::to_string(num_images) + " images in " + std::to_string(size) + " bytes");
  std::vector<std::pair<int64_t, std::string>> images;
  for (uint64_t i = 0; i < num_images; ++i) {
    uint32_t image_id = 0, camera_id = 0;
    double pose[7];
    read(&image_id, sizeof image_id);
    read(pose, sizeof pose);
    read(&camera_id, sizeof camera_id);
    std::string name;
    for (char c = 0;;) {
      read(&c, 1);
      if (c == '\0') break;
      name.push_back(c);
    }
    uint64_t num_points = 0;
    read(&num_points, sizeof num_points);
    if (num_points > size / 24) fail("image '" + name + "' holds more 2D points than the file has bytes for");
    in.seekg(static_cast<std::streamoff>(num_points * 24), std::ios::cur);  // x, y (double), point3D_id (int64)
    if (!in || static_cast<uint64_t>(in.tellg()) > size) fail("truncated in image '" + name + "'");
    images.emplace_back(image_id, name);
  }
  if (static_cast<uint64_t>(in.tellg()) != size) fail("has bytes after its last image");
  return images;
}

std::vector<std::pair<int64_t, std::string>> ReadModelImagesText(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(path + ": cannot read");
  std::vector<std::pair<int64_t, std::string>> images;
  std::string line;
  int line_no = 0;
  bool points_line = false;  // every image line is followed by its 2D points line
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() && !points_line) continue;
    if (!line.empty() && line[0] == '#') continue;
    if (points_line) {
      points_line = false;
      continue;
    }
    std::istringstream ss(line);
    int64_t id = 0, camera_id = 0;
    double pose[7];
    std::string name;
    ss >> id;
    for (double& v : pose) ss >> v;
    ss >> camera_id >> name;
    if (!ss) throw std::invalid_argument(path + ":" + std::to_string(line_no) + ": not an image line of images.txt");
    images.emplace_back(id, name);
    points_line = true;
  }
  return images;
}

// `command` and its own flags, then the bundle adjustment's and the threads' flags that the mapper and the image
// registrator share; abs_pose_min_num_inliers > 0 replaces COLMAP's default.
std::vector<std::string> MapperArguments(std::vector<std::string> command, const MapperOptions& options,
                                         int abs_pose_min_num_inliers) {
  command.insert(command.end(), {"--Mapper.ba_refine_focal_length", options.refine_focal_length ? "1" : "0",
                                 "--Mapper.ba_refine_extra_params", options.refine_extra_params ? "1" : "0",
                                 "--Mapper.num_threads", std::to_string(options.num_threads)});
  if (abs_pose_min_num_inliers > 0) {
    command.insert(command.end(), {"--Mapper.abs_pose_min_num_inliers", std::to_string(abs_pose_min_num_inliers)});
  }
  return command;
}

}  // namespace

std::vector<std::pair<int64_t, std::string>> ReadModelImages(const std::string& model_path) {
  const fs::path binary = fs::path(model_path) / "images.bin";
  if (fs::is_regular_file(binary)) return ReadModelImagesBinary(binary.string());
  return ReadModelImagesText((fs::path(model_path) / "images.txt").string());
}

ReconstructionSummary ColmapRunner::Register(const std::string& database_path, const std::string& input_model,
                                             const std::string& output_path, const MapperOptions& options) const {
  options.Check();
  if (!IsColmapModel(input_model)) throw std::invalid_argument(input_model + ": not a COLMAP model");
  fs::create_directories(output_path);
  Run(MapperArguments({"image_registrator", "--database_path", database_path, "--input_path", input_model,
                       "--output_path", output_path},
                      options, options.relaxed_abs_pose_min_num_inliers));
  Run({"bundle_adjuster", "--input_path", output_path, "--output_path", output_path,
       "--BundleAdjustment.refine_focal_length", options.refine_focal_length ? "1" : "0",
       "--BundleAdjustment.refine_extra_params", options.refine_extra_params ? "1" : "0"});
  return Analyze(output_path);
}

ReconstructionSummary ColmapRunner::Map(const std::string& database_path, const std::string& image_path,
                                        const std::string& output_path, const MapperOptions& options) const {
  options.Check();
  fs::create_directories(output_path);
  auto run_mapper = [&](int min_model_size, int abs_pose_min_num_inliers) {
    Run(MapperArguments({"mapper", "--database_path", database_path, "--image_path", image_path, "--output_path",
                         output_path, "--Mapper.min_model_size", std::to_string(min_model_size)},
                        options, abs_pose_min_num_inliers));
  };
  // COLMAP exits 1 when it keeps no model; then the next attempt, if any. Anything else is the error itself.
  struct Attempt {
    int min_model_size, abs_pose_min_num_inliers;
    std::string what;
  };
  std::vector<Attempt> attempts = {{options.min_model_size, 0, ""}};
  if (options.relaxed_abs_pose_min_num_inliers > 0) {
    attempts.push_back(
        {options.min_model_size, options.relaxed_abs_pose_min_num_inliers,
         "registering images on >= " + std::to_string(options.relaxed_abs_pose_min_num_inliers) + " inliers"});
  }
  if (options.fallback_min_model_size > 0) {
    attempts.push_back({options.fallback_min_model_size, options.relaxed_abs_pose_min_num_inliers,
                        "keeping models of >= " + std::to_string(options.fallback_min_model_size)});
  }
  for (size_t i = 0; i < attempts.size(); ++i) {
    try {
      run_mapper(attempts[i].min_model_size, attempts[i].abs_pose_min_num_inliers);
      break;
    } catch (const std::runtime_error&) {
      if (i + 1 == attempts.size() || HasModel(output_path)) throw;
      Log(LogLevel::kWarning) << "colmap mapper kept no model of >= " << attempts[i].min_model_size
                              << " images; mapping again, " << attempts[i + 1].what << "\n";
    }
  }
  ReconstructionSummary best;
  bool any = false;
  for (const auto& entry : fs::directory_iterator(output_path)) {
    if (!entry.is_directory() || !fs::exists(entry.path() / "images.bin")) continue;
    ReconstructionSummary s = Analyze(entry.path().string());
    if (!any || s.num_registered_images > best.num_registered_images) best = s;
    any = true;
  }
  if (!any) {
    throw std::runtime_error("colmap mapper produced no model in " + output_path +
                             " (too few verified matches to initialise)");
  }
  return best;
}

ReconstructionSummary ColmapRunner::Analyze(const std::string& model_path) const {
  ReconstructionSummary s = ParseModelAnalyzerOutput(Run({"model_analyzer", "--path", model_path}));
  s.model_path = model_path;
  return s;
}

void WritePairsFile(const std::string& path, const std::vector<std::pair<std::string, std::string>>& pairs) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write pairs file");
  for (const auto& [a, b] : pairs) {
    if (a.find(' ') != std::string::npos || b.find(' ') != std::string::npos) {
      throw std::invalid_argument("image names with spaces cannot be passed to COLMAP's pairs list: '" + a + "', '" +
                                  b + "'");
    }
    out << a << " " << b << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace superncn

namespace superncn {

int VerifyPairs(const ColmapRunner& colmap, const std::string& database_path,
                const std::vector<std::pair<std::string, std::string>>& pairs, const VerificationOptions& options) {
  if (pairs.empty()) return 0;
  // Beside the database, under its writer lock: a killed run leaves it where the next run overwrites it.
  const std::string pairs_path = database_path + ".verify_pairs.txt";
  WritePairsFile(pairs_path, pairs);
  try {
    colmap.VerifyMatches(database_path, pairs_path, options);
  } catch (...) {
    fs::remove(pairs_path);
    throw;
  }
  fs::remove(pairs_path);
  const Database db = Database::Open(database_path, Database::Mode::kReadOnly);
  int verified = 0;
  for (const auto& [a, b] : pairs) {
    const auto ia = db.ReadImageWithName(a), ib = db.ReadImageWithName(b);
    if (!ia || !ib) continue;
    const auto g = db.ReadTwoViewGeometry(ia->image_id, ib->image_id);
    if (g && !g->inlier_matches.empty()) ++verified;
  }
  return verified;
}

std::optional<ColmapRunner> CheckBeforeFirstWrite(const std::string& database_path,
                                                  const std::vector<std::string>& image_names, bool verify,
                                                  const std::string& colmap_path) {
  Database::CheckWritable(database_path);
  for (const auto& name : image_names) {
    if (name.find_first_of("\n\r") != std::string::npos) {
      std::string shown = name;
      for (char& c : shown) c = (c == '\n' || c == '\r') ? '?' : c;
      throw std::invalid_argument("image name '" + shown +
                                  "' contains a line break, which COLMAP's text files "
                                  "(pairs lists, image lists, models) cannot carry; rename it");
    }
  }
  if (!verify) return std::nullopt;
  for (const auto& name : image_names) {
    if (name.find_first_of(" \t") != std::string::npos) {
      throw std::invalid_argument("image name '" + name +
                                  "' contains a space: COLMAP's pairs list (its verification "
                                  "of the imported pairs) splits on spaces; rename it, or pass --skip_verification");
    }
    if (!name.empty() && name[0] == '#') {
      throw std::invalid_argument("image name '" + name +
                                  "' starts with '#': COLMAP's pairs list (its verification "
                                  "of the imported pairs) reads such a line as a comment; rename it, or pass "
                                  "--skip_verification");
    }
  }
  return ColmapRunner(colmap_path);
}

}  // namespace superncn
