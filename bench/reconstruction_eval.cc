#include "bench/reconstruction_eval.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "colmap_db/colmap_runner.h"
#include "colmap_plugin/match_pipeline.h"
#include "util/image_files.h"
#include "util/timer.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

// The mapper and the analysis shared by both pipelines; a mapper that builds no model is a result, not an error.
void MapAndScore(const CollectionSpec& spec, const std::string& db_path, const std::string& sparse_dir,
                 const ReconstructionEvalOptions& o, ReconstructionResult* r) {
  const ColmapRunner colmap;
  // The mapper exactly as `superncn_colmap_match --reconstruct` runs it (COLMAP's minimum model size 10; when that
  // keeps no model, a second run keeping models of >= 3), so the report shows what a user gets.
  MapperOptions mapper = MapperOptions::ForIntrinsics(false);
  mapper.num_threads = o.num_threads;
  try {
    const ReconstructionSummary s = colmap.Map(db_path, spec.image_path, sparse_dir, mapper);
    r->ok = true;
    r->registered = s.num_registered_images;
    r->points = s.num_points;
    r->track_length = s.mean_track_length;
    r->reprojection_error = s.mean_reprojection_error;
    if (!spec.centres.empty()) {
      const std::string text_dir = sparse_dir + "_txt";
      colmap.ExportModelText(s.model_path, text_dir);
      const std::vector<double> errors = AlignedCentreErrors(ReadModelCentres(text_dir + "/images.txt"), spec.centres);
      r->aligned = static_cast<int>(errors.size());
      if (!errors.empty()) {
        r->centre_error_mean = std::accumulate(errors.begin(), errors.end(), 0.0) / errors.size();
        std::vector<double> sorted = errors;
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        r->centre_error_median = sorted[sorted.size() / 2];
      }
    }
  } catch (const std::exception& e) {
    // The table gets a short reason; the full COLMAP message goes to the log.
    r->error = r->ok ? "model export failed" : "mapper built no model";
    std::cerr << spec.name << ": " << e.what() << "\n";
  }
}

// A fresh result and an emptied work folder for one pipeline run.
ReconstructionResult StartRun(const CollectionSpec& spec, const std::string& method, const std::string& work_dir,
                              const ReconstructionEvalOptions& o) {
  o.Check();
  ReconstructionResult r;
  r.collection = spec.name;
  r.method = method;
  r.num_images = static_cast<int>(ListImageNames(spec.image_path).size());
  fs::remove_all(work_dir);
  fs::create_directories(work_dir);
  return r;
}

}  // namespace

void ReconstructionEvalOptions::Check() const {
  refinement.Check();
  if (max_image_size < 64) throw std::invalid_argument("ReconstructionEvalOptions::max_image_size must be >= 64");
  if (num_threads < 1) throw std::invalid_argument("ReconstructionEvalOptions::num_threads must be >= 1");
}

ReconstructionResult ReconstructWithSuperNCN(const CollectionSpec& spec, const std::string& work_dir,
                                             const ReconstructionEvalOptions& o) {
  ReconstructionResult r = StartRun(spec, o.refinement.enabled ? "superncn_refined" : "superncn", work_dir, o);
  const auto t0 = Clock::now();
  MatchPipelineOptions m;
  m.refinement = o.refinement;
  m.import.database_path = work_dir + "/database.db";
  m.import.image_path = spec.image_path;
  m.pairing = spec.pairing;
  m.sequential_overlap = spec.sequential_overlap;
  m.weights = o.weights.empty() ? DefaultWeightsPath() : o.weights;
  m.matcher = o.matcher;
  m.matcher.max_image_size = o.max_image_size;
  m.matcher.num_threads = o.num_threads;
  // COLMAP verifies and maps on one thread (ImportOptions::colmap_threads' default): reproducible runs.
  RunMatchPipeline(m);  // what `superncn_colmap_match` runs; its --reconstruct step is MapAndScore's mapper call
  MapAndScore(spec, m.import.database_path, work_dir + "/sparse", o, &r);
  r.seconds = SecondsSince(t0);
  return r;
}

ReconstructionResult ReconstructWithColmapSift(const CollectionSpec& spec, const std::string& work_dir,
                                               const ReconstructionEvalOptions& o) {
  ReconstructionResult r = StartRun(spec, "colmap_sift", work_dir, o);
  const auto t0 = Clock::now();
  const ColmapRunner colmap;
  const std::string db_path = work_dir + "/database.db";
  colmap.ExtractSift(db_path, spec.image_path, o.num_threads, o.max_image_size);
  colmap.MatchSift(db_path, spec.pairing, "", spec.sequential_overlap, o.num_threads);
  MapAndScore(spec, db_path, work_dir + "/sparse", o, &r);
  r.seconds = SecondsSince(t0);
  return r;
}

std::map<std::string, cv::Vec3d> ReadModelCentres(const std::string& images_txt) {
  std::ifstream in(images_txt);
  if (!in) throw std::runtime_error(images_txt + ": cannot open");
  std::map<std::string, cv::Vec3d> centres;
  std::string line;
  bool points_line = false;  // images.txt alternates an image line and its 2D-points line
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '#') continue;
    if (points_line) {  // may be empty: an image without observations
      points_line = false;
      continue;
    }
    if (line.empty()) continue;
    points_line = true;
    std::istringstream ss(line);
    long id = 0, camera = 0;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name;
    if (!(ss >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera >> name)) {
      throw std::runtime_error(images_txt + ": malformed image line: " + line);
    }
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    const Eigen::Vector3d c = -(q.normalized().toRotationMatrix().transpose() * Eigen::Vector3d(tx, ty, tz));
    centres[name] = cv::Vec3d(c.x(), c.y(), c.z());
  }
  return centres;
}

std::vector<double> AlignedCentreErrors(const std::map<std::string, cv::Vec3d>& estimated,
                                        const std::map<std::string, cv::Vec3d>& ground_truth) {
  std::vector<std::string> common;
  for (const auto& [name, c] : estimated) {
    if (ground_truth.count(name)) common.push_back(name);
  }
  if (common.size() < 3) return {};
  Eigen::Matrix3Xd src(3, common.size()), dst(3, common.size());
  for (size_t i = 0; i < common.size(); ++i) {
    const cv::Vec3d& e = estimated.at(common[i]);
    const cv::Vec3d& g = ground_truth.at(common[i]);
    src.col(i) << e[0], e[1], e[2];
    dst.col(i) << g[0], g[1], g[2];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(src, dst, true);
  std::vector<double> errors;
  for (size_t i = 0; i < common.size(); ++i) {
    const Eigen::Vector3d aligned = T.topLeftCorner<3, 3>() * src.col(i) + T.topRightCorner<3, 1>();
    errors.push_back((aligned - dst.col(i)).norm());
  }
  return errors;
}

}  // namespace superncn
