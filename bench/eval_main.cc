// superncn_eval: the paper's benchmark in one command. Relative pose (strecha, middlebury, scannet, megadepth; aachen
// apart as pseudo ground truth), cross-condition homographies (webcam_frankfurt day x night with seeded warps, EVD) and
// reconstructions (sfm/ collections and strecha), for SuperNCN, its ablations and the classical baselines; writes
// REPORT.md, PNG plots and per-pair CSVs into --output_dir. bench/run_eval.sh calls it.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include "bench/eval_flags.h"
#include "bench/eval_method.h"
#include "bench/homography_eval.h"
#include "bench/pose_eval.h"
#include "bench/reconstruction_eval.h"
#include "colmap_db/colmap_runner.h"
#include "colmap_plugin/presets.h"
#include "util/command_main.h"
#include "util/plot.h"
#include "util/timer.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;

struct EvalOptions {
  // ../shared/data (eval/ and sfm/ inside).
  std::string data_dir = "../shared/data";
  // Where REPORT.md, plots and CSVs go.
  std::string output_dir;
  // Scratch space (COLMAP databases, resized images).
  std::string work_dir = "build/eval_work";
  // The shipped model ("" = installed default) and the no-domain-adaptation ablation ("" = skip).
  std::string weights, weights_noda;
  // Preset every SuperNCN method and reconstruction starts from, under its own (colmap_plugin/presets.h).
  std::string base_preset = "default";
  // Long side of every image in the pose and homography protocols (all methods, intrinsics rescaled).
  int max_image_size = 512;
  // Long side both reconstruction pipelines extract at.
  int reconstruction_image_size = 640;
  // Seeded sample of webcam_frankfurt's 25 x 10 day x night pairs (<= 0: all 250).
  int frankfurt_pairs = 100;
  // Seed of that sample and of the homographies.
  unsigned seed = 2024;
  // RANSAC threshold of the essential matrix, pixels of the evaluated images.
  double pose_ransac_px = 1.0;
  // Methods to run (empty: all).
  std::vector<std::string> methods;
  // Reconstruction collections to run (empty: all), e.g. sfm/opensfm_berlin.
  std::vector<std::string> collections;
  // Protocols to run.
  std::vector<std::string> protocols = {"pose", "homography", "reconstruction"};
  // CPU threads.
  int num_threads = 2;

  void Check() const {
    if (output_dir.empty()) throw std::invalid_argument("--output_dir is required");
    if (max_image_size < 64 || reconstruction_image_size < 64) throw std::invalid_argument("image sizes must be >= 64");
    if (num_threads < 1) throw std::invalid_argument("--num_threads must be >= 1");
    if (const std::string problem = CommandPresetProblem(base_preset); !problem.empty()) {
      throw std::invalid_argument("--base_preset: " + problem);  // an ablation without NC would not turn NC off here
    }
    for (const auto& p : protocols) {
      if (p != "pose" && p != "homography" && p != "reconstruction") {
        throw std::invalid_argument("--protocols: unknown protocol " + p);
      }
    }
  }
};

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, v);
  return buf;
}

// The report's methods, in its order: the SuperNCN presets the model card compares (colmap_plugin/presets.h; no_da:
// the defaults with --weights_noda), then the baselines.
std::vector<std::string> ReportMethodNames() {
  return {"superncn",
          "superncn_refined",
          "superncn_network",
          "superncn_network_refined",
          "superncn_no_nc",
          "superncn_no_lc",
          "superncn_no_nc_lc",
          "superncn_no_da",
          "superncn_no_ha",
          "superncn_nms4",
          "sift",
          "akaze",
          "orb_gms",
          "colmap_sift"};
}

// The matcher options every SuperNCN method of o starts from: the base preset's.
SuperNCNMatcherOptions BaseMatcherOptions(const EvalOptions& o) {
  SuperNCNMatcherOptions m;
  KeypointAdjustmentOptions unused_refinement;
  ApplyMatchPreset(FindMatchPreset(o.base_preset), &m, &unused_refinement);
  return m;
}

std::unique_ptr<EvalMethod> MakeMethod(const EvalOptions& o, const std::string& name) {
  if (name.rfind("superncn", 0) != 0) return MakeBaselineMethod(name, o.work_dir, o.num_threads);
  SuperNCNMatcherOptions m = BaseMatcherOptions(o);
  m.max_image_size = o.max_image_size;
  m.num_threads = o.num_threads;
  if (name == "superncn_no_da") {
    if (o.weights_noda.empty()) throw std::invalid_argument("--methods superncn_no_da needs --weights_noda");
    return MakeNamedSuperNCNMethod("superncn", name, o.weights_noda, m, NoRefinement(), false);
  }
  const std::string weights = o.weights.empty() ? DefaultWeightsPath() : o.weights;
  return MakeNamedSuperNCNMethod(name, name, weights, m, NoRefinement(), false);
}

std::vector<std::unique_ptr<EvalMethod>> MakeMethods(const EvalOptions& o) {
  std::vector<std::unique_ptr<EvalMethod>> methods;
  for (const std::string& name : o.methods.empty() ? ReportMethodNames() : o.methods) {
    if (name == "superncn_no_da" && o.weights_noda.empty() && o.methods.empty()) continue;
    methods.push_back(MakeMethod(o, name));
  }
  return methods;
}

// ---------------------------------------------------------------- relative pose

struct PoseSet {
  std::string name;
  std::vector<PosePair> pairs;
  bool pseudo_ground_truth = false;
};

std::vector<PoseSet> LoadPoseSets(const std::string& eval) {
  std::vector<PoseSet> sets;
  for (const std::string scene : {"fountain-P11", "Herz-Jesus-P8"}) {
    sets.push_back({"strecha/" + scene, LoadStrechaPairs(eval + "/strecha/" + scene, "strecha/" + scene)});
  }
  for (const std::string scene : {"templeSparseRing", "dinoSparseRing"}) {
    sets.push_back({"middlebury/" + scene, LoadMiddleburyPairs(eval + "/middlebury_mview/" + scene, scene)});
  }
  sets.push_back({"scannet_sample", LoadSuperGluePairs(eval + "/scannet_sample/scannet_sample_pairs_with_gt.txt",
                                                       eval + "/scannet_sample/images", "scannet_sample")});
  sets.push_back({"megadepth_pair", LoadSuperGluePairs(eval + "/megadepth_pair/pair_with_gt.txt",
                                                       eval + "/megadepth_pair", "megadepth_pair")});
  sets.push_back({"aachen_night_sample",
                  LoadColmapPosePairs(eval + "/aachen_night_sample/poses_intrinsics.txt", eval + "/aachen_night_sample",
                                      "aachen_night_sample"),
                  true});
  return sets;
}

struct PoseRecord {
  std::string set, pair, method;
  double baseline = 0;
  PoseError error;
};

std::vector<PoseRecord> RunPose(const EvalOptions& o, const std::vector<PoseSet>& sets,
                                std::vector<std::unique_ptr<EvalMethod>>* methods) {
  std::vector<PoseRecord> records;
  for (const PoseSet& set : sets) {
    for (auto& method : *methods) {
      const auto t0 = Clock::now();
      const auto results = RunPosePairs(set.pairs, "pose_" + std::to_string(&set - sets.data()), o.max_image_size,
                                        o.pose_ransac_px, method.get());
      for (size_t i = 0; i < set.pairs.size(); ++i) {
        const PosePair& p = set.pairs[i];
        PoseRecord r;
        r.set = set.name;
        r.pair = fs::path(p.view0.path).filename().string() + "|" + fs::path(p.view1.path).filename().string();
        r.method = method->name();
        r.baseline = cv::norm(p.t);
        r.error = results[i].error;
        records.push_back(r);
      }
      std::cerr << "pose " << set.name << " " << method->name() << ": " << set.pairs.size() << " pairs, "
                << Fmt("%.1f", SecondsSince(t0)) << " s\n";
    }
  }
  return records;
}

// ---------------------------------------------------------------- reporting helpers

std::vector<std::string> MethodNames(const std::vector<std::unique_ptr<EvalMethod>>& methods) {
  std::vector<std::string> names;
  for (const auto& m : methods) names.push_back(m->name());
  return names;
}

std::string PoseTable(const std::vector<PoseRecord>& records, const std::vector<std::string>& sets,
                      const std::vector<std::string>& methods, const std::string& label) {
  std::ostringstream out;
  out << "| " << label
      << " | method | pairs | R<1° | R<2° | R<5° | R<10° | t<0.1 | t<0.25 | t<0.5 | matches | inliers |\n"
      << "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& set : sets) {
    for (const auto& method : methods) {
      std::vector<PoseError> errors;
      for (const auto& r : records) {
        if (r.method == method && (set == "all" ? r.set.rfind("aachen", 0) != 0 : r.set == set))
          errors.push_back(r.error);
      }
      if (errors.empty()) continue;
      const PoseMetrics m = SummarisePose(errors);
      out << "| " << set << " | " << method << " | " << m.num_pairs;
      for (double v : m.rotation_success) out << " | " << Fmt("%.3f", v);
      for (double v : m.translation_success) out << " | " << Fmt("%.3f", v);
      out << " | " << Fmt("%.0f", m.mean_matches) << " | " << Fmt("%.0f", m.mean_inliers) << " |\n";
    }
  }
  return out.str();
}

// Success ratio (R < 5°, t < 0.25 |T|) against the distance between camera centres, pairs in equal-count bins.
void PosePlot(const std::string& path, const std::string& set, const std::vector<PoseRecord>& records,
              const std::vector<std::string>& methods) {
  std::vector<double> baselines;
  for (const auto& r : records) {
    if (r.set == set && r.method == methods.front()) baselines.push_back(r.baseline);
  }
  std::sort(baselines.begin(), baselines.end());
  const int bins = std::clamp(static_cast<int>(baselines.size()) / 6, 1, 5);
  std::vector<double> edges;  // upper edges
  for (int b = 1; b <= bins; ++b)
    edges.push_back(baselines[std::min(baselines.size() - 1, baselines.size() * b / bins)]);
  edges.back() = baselines.back();
  PlotPanel rot{set + ": rotation error < 5 deg", "distance between camera centres", "success ratio", {}};
  PlotPanel trans{set + ": translation error < 0.25 |T|", "distance between camera centres", "success ratio", {}};
  for (const auto& method : methods) {
    PlotSeries sr{method, {}, {}}, st{method, {}, {}};
    for (int b = 0; b < bins; ++b) {
      const double lo = b == 0 ? -1 : edges[b - 1], hi = edges[b];
      double n = 0, ok_r = 0, ok_t = 0, centre = 0;
      for (const auto& r : records) {
        if (r.set != set || r.method != method || r.baseline <= lo || r.baseline > hi) continue;
        ++n;
        ok_r += r.error.rotation_deg < 5;
        ok_t += r.error.translation < 0.25;
        centre += r.baseline;
      }
      if (n == 0) continue;
      sr.x.push_back(centre / n);
      sr.y.push_back(ok_r / n);
      st.x.push_back(centre / n);
      st.y.push_back(ok_t / n);
    }
    rot.series.push_back(sr);
    trans.series.push_back(st);
  }
  WritePlot(path, {rot, trans});
}

std::string SafeName(std::string s) {
  for (char& c : s) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  return s;
}

// ---------------------------------------------------------------- main

// The command's flags into *o.
void AddEvalFlags(CLI::App* app, EvalOptions* o) {
  app->add_option("--data_dir", o->data_dir, "shared data folder (eval/, sfm/)")->capture_default_str();
  app->add_option("--output_dir", o->output_dir, "report folder")->required();
  app->add_option("--work_dir", o->work_dir, "scratch folder")->capture_default_str();
  AddWeightsFlag(app, &o->weights);
  app->add_option("--weights_noda", o->weights_noda, "the no-domain-adaptation ablation checkpoint (optional)");
  app->add_option("--base_preset", o->base_preset,
                  "preset every SuperNCN method starts from, e.g. adapted (8 warps) for v9")
      ->capture_default_str();
  app->add_option("--max_image_size", o->max_image_size, "long side, pose + homography")->capture_default_str();
  app->add_option("--reconstruction_image_size", o->reconstruction_image_size, "long side, reconstructions")
      ->capture_default_str();
  app->add_option("--frankfurt_pairs", o->frankfurt_pairs, "webcam_frankfurt day x night pairs drawn (seeded)")
      ->capture_default_str();
  app->add_option("--seed", o->seed, "seed of the drawn pairs and warps")->capture_default_str();
  app->add_option("--protocols", o->protocols, "any of pose, homography, reconstruction")->capture_default_str();
  std::string names;
  for (const std::string& name : ReportMethodNames()) names += " " + name;
  app->add_option(
      "--methods", o->methods,
      "default:" + names + "; also any superncn_<preset> (colmap_plugin/presets.h), with _refined or _search");
  AddThreadsFlag(app, &o->num_threads);
  app->add_option("--collections", o->collections,
                  "subset of the reconstruction collections (sfm/<name>, strecha/<scene>)");
}

// The report's head: date, machine, model, methods and the rules every protocol follows.
void WriteReportHead(const EvalOptions& o, const SuperNCNMatcher& probe, std::ostringstream& report) {
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%d", std::gmtime(&now));
  report
      << "# SuperNCN evaluation report (" << date << ")\n\n"
      << "Produced by `bench/run_eval.sh` (`superncn_eval`), CPU only, " << o.num_threads << " threads, "
      << std::thread::hardware_concurrency() << " cores.\n"
      << "Model: `" << fs::path(o.weights.empty() ? DefaultWeightsPath() : o.weights).filename().string() << "` ("
      << probe.ModelDescription() << ")"
      << (o.weights_noda.empty() ? "" : "; no-DA ablation: `" + fs::path(o.weights_noda).filename().string() + "`")
      << (o.base_preset == "default" ? "" : "; every SuperNCN method on top of preset `" + o.base_preset + "`")
      << ".\n\n"
      << "Methods: `superncn` (the shipped model and defaults through SuperNCNMatcher, the code path of "
         "superncn_colmap_match: the network's matches and SIFT's in one keypoint list), "
         "`superncn_refined` (superncn with the featuremetric keypoint refinement of refinement/, on each pair's "
         "two-view tracks), `superncn_network` / `superncn_network_refined` (the network alone, without SIFT), "
         "`superncn_no_nc` (its stage-1 keypoints + mutual nearest neighbour: the paper's SuperPoint+KNN, no SIFT), "
         "`superncn_no_lc` (the paper's merge, without the local-consistency filter on keypoint matches), "
         "`superncn_no_nc_lc` (mutual nearest neighbour + the local-consistency filter and guided matching: NC "
         "alone ablated from the shipped pipeline), "
         "`superncn_no_da` (the same schedule without the domain classifier), `superncn_no_ha` (the shipped "
         "pipeline with the paper's keypoints: no homographic adaptation, quadrant argmax), `superncn_nms4` "
         "(superncn_no_ha with keypoint NMS of radius 4, the precision-first setting), `sift` / `akaze` (OpenCV, 1000 "
         "strongest keypoints, KNN + Lowe ratio 0.75), `orb_gms` (10000 ORB + the project's GMS: Debian's OpenCV "
         "has no xfeatures2d), `colmap_sift` (colmap feature_extractor + matches_importer, CPU, its raw matches "
         "read back from the database).\n\n"
      << "Rules: every method sees the same images at the same resolution (long side " << o.max_image_size
      << " px for pose and homography; intrinsics rescaled with the image); per-image features are computed once "
         "per set; a pair with too few matches or a failed RANSAC counts as a failure (infinite error), never "
         "dropped.\n\n";
}

// Section 1: relative pose on every pose set (pose_pairs.csv, one plot per set of 6 or more pairs).
void ReportPose(const EvalOptions& o, const std::string& eval, const std::vector<std::string>& names,
                std::vector<std::unique_ptr<EvalMethod>>* methods, std::ostringstream& report) {
  const auto t0 = Clock::now();
  const std::vector<PoseSet> sets = LoadPoseSets(eval);
  const std::vector<PoseRecord> records = RunPose(o, sets, methods);
  std::ofstream csv(o.output_dir + "/pose_pairs.csv");
  csv << "set,pair,method,baseline,rotation_deg,translation,matches,inliers\n";
  for (const auto& r : records) {
    csv << r.set << "," << r.pair << "," << r.method << "," << r.baseline << "," << r.error.rotation_deg << ","
        << r.error.translation << "," << r.error.num_matches << "," << r.error.num_inliers << "\n";
  }
  std::vector<std::string> bench_sets, pseudo_sets;
  for (const auto& s : sets) (s.pseudo_ground_truth ? pseudo_sets : bench_sets).push_back(s.name);
  report << "## 1. Relative pose\n\n"
         << "Essential matrix with the 5-point solver in RANSAC (cv::findEssentialMat, threshold " << o.pose_ransac_px
         << " px of the evaluated image, confidence 0.9999) and cv::recoverPose. R_err = arccos((tr(R^T R_hat) - 1) "
            "/ 2); t_err = ||(|T|/|T_hat|) T_hat - T|| / |T|. Pairs: strecha all pairs, middlebury neighbouring "
            "views around the ring, scannet_sample 15, megadepth_pair 1. Success ratios:\n\n"
         << PoseTable(records, bench_sets, names, "set") << "\n"
         << "All benchmark sets together (aachen excluded):\n\n"
         << PoseTable(records, {"all"}, names, "set") << "\n"
         << "aachen_night_sample, reported apart: the night query's pose is a PixLoc estimate, not ground truth "
            "(all pairs of its 4 images: 3 night-day, 3 day-day):\n\n"
         << PoseTable(records, pseudo_sets, names, "set") << "\n";
  for (const auto& s : sets) {
    if (s.pairs.size() < 6) continue;
    const std::string png = "pose_" + SafeName(s.name) + ".png";
    PosePlot(o.output_dir + "/" + png, s.name, records, names);
    report << "![" << s.name << "](" << png << ")\n";
  }
  report << "\nPer-pair errors: `pose_pairs.csv`. Protocol time: " << Fmt("%.0f", SecondsSince(t0)) << " s.\n\n";
}

// Section 2: cross-condition homographies (webcam_frankfurt day x night, EVD; homography_pairs.csv and plots).
void ReportHomographies(const EvalOptions& o, const std::string& eval,
                        std::vector<std::unique_ptr<EvalMethod>>* methods, std::ostringstream& report) {
  const auto t0 = Clock::now();
  HomographyPairsOptions hp;
  hp.max_image_size = o.max_image_size;
  hp.max_pairs = o.frankfurt_pairs;
  hp.seed = o.seed;
  const std::vector<std::pair<std::string, std::vector<HomographyPair>>> sets = {
      {"webcam_frankfurt day x night",
       MakeConditionPairs(eval + "/webcam_frankfurt", eval + "/webcam_frankfurt/conditions.txt", hp)},
      {"evd", MakeEvdPairs(eval + "/evd", hp)}};
  {
    std::ofstream list(o.output_dir + "/frankfurt_pairs.txt");
    for (const auto& p : sets[0].second) list << p.name << "\n";
  }
  std::ofstream csv(o.output_dir + "/homography_pairs.csv");
  csv << "set,pair,method,corner_error,precision_3,matches\n";
  report << "## 2. Cross-condition homographies\n\n"
         << "webcam_frankfurt: a seeded sample (seed " << o.seed << ") of " << sets[0].second.size()
         << " of the 25 day x 10 night pairs of conditions.txt (list: `frankfurt_pairs.txt`), the night image "
            "warped by a seeded random homography from the trainer's generator (the ground truth; the static "
            "camera itself is good to ~2 px). EVD: 15 extreme-viewpoint pairs, H rescaled to the resized images. "
            "RANSAC homography (3 px); share of pairs with mean corner error below 3 / 5 / 10 px; MMA = share of "
            "matches within t px of the ground truth, averaged over pairs; rep@3 = the detector's repeatability at 3 "
            "px.\n\n"
         << "| set | method | pairs | H err<3px | <5px | <10px | MMA@3 | MMA@5 | MMA@10 | matches | rep@3 |\n"
         << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (size_t s = 0; s < sets.size(); ++s) {
    PlotPanel mma{sets[s].first + ": matching precision", "threshold (px)", "MMA", {}};
    for (auto& method : *methods) {
      std::vector<HomographyPairResult> per_pair;
      const HomographyMetrics m =
          EvaluateHomography("homography_" + std::to_string(s), sets[s].second, method.get(), &per_pair);
      for (const auto& r : per_pair) {
        csv << sets[s].first << "," << r.name << "," << method->name() << "," << r.corner_error << "," << r.precision_3
            << "," << r.num_matches << "\n";
      }
      report << "| " << sets[s].first << " | " << method->name() << " | " << m.num_pairs << " | "
             << Fmt("%.3f", m.success_3) << " | " << Fmt("%.3f", m.success_5) << " | " << Fmt("%.3f", m.success_10)
             << " | " << Fmt("%.3f", m.precision.at(3)) << " | " << Fmt("%.3f", m.precision.at(5)) << " | "
             << Fmt("%.3f", m.precision.at(10)) << " | " << Fmt("%.0f", m.mean_matches) << " | "
             << Fmt("%.3f", m.repeatability_3) << " |\n";
      PlotSeries series{method->name(), {}, {}};
      for (const auto& [t, v] : m.precision) {
        series.x.push_back(t);
        series.y.push_back(v);
      }
      mma.series.push_back(series);
      std::cerr << "homography " << sets[s].first << " " << method->name() << " done\n";
    }
    const std::string png = "homography_" + SafeName(sets[s].first) + ".png";
    WritePlot(o.output_dir + "/" + png, {mma});
    report << (s + 1 == sets.size() ? "\n" : "");
    report.flush();
  }
  for (const auto& s : sets) {
    report << "![" << s.first << "](homography_" << SafeName(s.first) << ".png)\n";
  }
  report << "\nPer-pair results: `homography_pairs.csv`. Protocol time: " << Fmt("%.0f", SecondsSince(t0)) << " s.\n\n";
}

// The per-stage timings of the matching protocols.
void ReportTimings(const EvalOptions& o, const std::vector<std::unique_ptr<EvalMethod>>& methods,
                   std::ostringstream& report) {
  report << "## Timings (pose + homography protocols, " << o.max_image_size << " px)\n\n"
         << "| method | images | s / image (features) | pairs | s / pair (matching) |\n|---|---|---|---|---|\n";
  for (const auto& m : methods) {
    const MethodTimes& t = m->times();
    report << "| " << m->name() << " | " << t.images << " | " << Fmt("%.3f", t.images ? t.features / t.images : 0.0)
           << " | " << t.pairs << " | " << Fmt("%.3f", t.pairs ? t.matching / t.pairs : 0.0) << " |\n";
  }
  report << "\nSuperNCN's matching time is the 4D neighbourhood consensus (the merge takes < 0.01 s); colmap_sift's "
            "times include process start and database I/O.\n\n";
}

// Section 3: reconstructions of the sfm/ collections and the strecha scenes, SuperNCN against COLMAP's SIFT; the
// report is written after each one (write_report), so an interrupted run keeps what it measured.
void ReportReconstructions(const EvalOptions& o, const std::string& eval, const std::string& sfm,
                           std::ostringstream& report, const std::function<void(const std::string&)>& write_report) {
  std::vector<CollectionSpec> collections;
  for (const std::string c : {"hloc_sacre_coeur", "openmvg_sceaux_castle", "opensfm_berlin"}) {
    collections.push_back({"sfm/" + c, sfm + "/" + c + "/images", ImagePairing::kExhaustive, 3, {}});
  }
  collections.push_back({"sfm/opensfm_lund", sfm + "/opensfm_lund/images", ImagePairing::kSequential, 3, {}});
  for (const std::string scene : {"fountain-P11", "Herz-Jesus-P8"}) {
    const std::string dir = eval + "/strecha/" + scene;
    collections.push_back({"strecha/" + scene, dir + "/images", ImagePairing::kExhaustive, 3, LoadStrechaCentres(dir)});
  }
  ReconstructionEvalOptions ro;
  ro.max_image_size = o.reconstruction_image_size;
  ro.weights = o.weights;
  ro.num_threads = o.num_threads;
  ro.matcher = BaseMatcherOptions(o);
  report
      << "## 3. Reconstruction\n\n"
      << "Each collection through `superncn_colmap_match` (RunMatchPipeline: SuperNCN matches + COLMAP "
         "verification) and COLMAP's own SIFT pipeline (feature_extractor, exhaustive_matcher or "
         "sequential_matcher), both at a long side of "
      << o.reconstruction_image_size
      << " px, the same pairing (exhaustive; opensfm_lund sequential with 3 neighbours), then `colmap mapper` "
         "as `superncn_colmap_match --reconstruct` runs it: COLMAP's defaults (minimum model size 10), and when that "
         "keeps no model a second run keeping models of >= 3 images (camera model SIMPLE_RADIAL, focal from EXIF "
         "or 1.2 x max side); the largest model is reported. strecha: camera "
         "centre error in metres after a similarity alignment (Umeyama) of the registered images to the ground "
         "truth.\n\n"
      << "| collection | method | images | registered | 3D points | track length | reproj. err (px) | "
         "centre err mean / median (m) | time (s) |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& c : collections) {
    if (!o.collections.empty() &&
        std::find(o.collections.begin(), o.collections.end(), c.name) == o.collections.end()) {
      continue;
    }
    for (const bool superncn : {true, false}) {
      const std::string method_name = superncn ? "superncn" : "colmap_sift";
      if (!o.methods.empty() && std::find(o.methods.begin(), o.methods.end(), method_name) == o.methods.end()) {
        continue;  // --methods without it
      }
      const std::string dir = o.work_dir + "/reconstruction/" + SafeName(c.name) + (superncn ? "_superncn" : "_sift");
      ReconstructionResult r;
      try {
        r = superncn ? ReconstructWithSuperNCN(c, dir, ro) : ReconstructWithColmapSift(c, dir, ro);
      } catch (const std::exception& e) {  // one broken collection must not cost the rest of the report
        r.collection = c.name;
        r.method = superncn ? "superncn" : "colmap_sift";
        r.error = std::string(e.what()).substr(0, std::string(e.what()).find('\n'));
      }
      report << "| " << c.name << " | " << r.method << " | " << r.num_images << " | "
             << (r.ok ? std::to_string(r.registered) : "0 (" + r.error + ")") << " | " << r.points << " | "
             << Fmt("%.2f", r.track_length) << " | " << Fmt("%.2f", r.reprojection_error) << " | "
             << (r.centre_error_mean < 0
                     ? std::string("-")
                     : Fmt("%.3f", r.centre_error_mean) + " / " + Fmt("%.3f", r.centre_error_median))
             << " | " << Fmt("%.0f", r.seconds) << " |\n";
      std::cerr << "reconstruction " << c.name << " " << r.method << ": " << r.registered << "/" << r.num_images
                << " in " << Fmt("%.0f", r.seconds) << " s\n";
      write_report("(evaluation in progress)\n");
    }
  }
  report << "\n";
}

int Run(int argc, char** argv) {
  EvalOptions o;
  CLI::App app{"SuperNCN evaluation: relative pose, cross-condition homographies, reconstructions -> REPORT.md"};
  AddEvalFlags(&app, &o);
  CLI11_PARSE(app, argc, argv);
  o.Check();
  const auto t_total = Clock::now();
  const std::string eval = o.data_dir + "/eval", sfm = o.data_dir + "/sfm";
  fs::create_directories(o.output_dir);
  fs::create_directories(o.work_dir);
  auto has = [&](const std::string& p) {
    return std::find(o.protocols.begin(), o.protocols.end(), p) != o.protocols.end();
  };
  auto methods = MakeMethods(o);
  const std::vector<std::string> names = MethodNames(methods);
  const SuperNCNMatcher probe(SuperNCNMatcherOptions{}, o.weights.empty() ? DefaultWeightsPath() : o.weights, false);

  std::ostringstream report;
  // Written after every protocol, so an interrupted evaluation still leaves what it measured.
  auto write_report = [&](const std::string& suffix) {
    std::ofstream out(o.output_dir + "/REPORT.md");
    out << report.str() << suffix;
    if (!out) throw std::runtime_error(o.output_dir + "/REPORT.md: cannot write");
  };
  WriteReportHead(o, probe, report);
  const std::string in_progress = "(evaluation in progress)\n";
  if (has("pose")) {
    ReportPose(o, eval, names, &methods, report);
    write_report(in_progress);
  }
  if (has("homography")) {
    ReportHomographies(o, eval, &methods, report);
    write_report(in_progress);
  }
  if (has("pose") || has("homography")) ReportTimings(o, methods, report);
  if (has("reconstruction")) ReportReconstructions(o, eval, sfm, report, write_report);
  report << "Total evaluation time: " << Fmt("%.0f", SecondsSince(t_total)) << " s.\n";
  write_report("");
  std::cout << "wrote " << o.output_dir << "/REPORT.md\n";
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
