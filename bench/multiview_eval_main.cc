// superncn_multiview_eval: the validation protocol on real 3D structure. Every pair of a strecha-format scene
// (images/ + cameras/ with ground-truth cameras, e.g. train/multiview/strecha_entry-P10) is matched by each method;
// prints relative-pose success (5-point RANSAC, as the pose protocol) and the matches' symmetric epipolar error under
// the ground-truth cameras: the share within 1 / 3 px, and the number within 3 px (true matches kept for COLMAP).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "bench/classical_features.h"
#include "bench/eval_flags.h"
#include "bench/eval_method.h"
#include "bench/pose_eval.h"
#include "bench/reconstruction_eval.h"
#include "colmap_plugin/match_pipeline_flags.h"
#include "colmap_plugin/matcher_flags.h"
#include "util/command_main.h"
#include "util/timer.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;

struct MultiviewSummary {
  PoseMetrics pose;
  double epipolar_1 = 0, epipolar_3 = 0;  // mean over pairs of the share of matches within 1 / 3 px
  double correct_3 = 0;                   // mean over pairs of the number of matches within 3 px
  double median_rotation_deg = 0;
};

MultiviewSummary Summarise(const std::vector<PosePairResult>& results) {
  MultiviewSummary s;
  std::vector<PoseError> errors;
  std::vector<double> rotations;
  for (const auto& r : results) {
    errors.push_back(r.error);
    rotations.push_back(r.error.rotation_deg);
    int within_1 = 0, within_3 = 0;
    for (double d : r.epipolar_px) {
      within_1 += d < 1;
      within_3 += d < 3;
    }
    const double n = std::max<size_t>(r.epipolar_px.size(), 1);
    s.epipolar_1 += within_1 / n;
    s.epipolar_3 += within_3 / n;
    s.correct_3 += within_3;
  }
  s.pose = SummarisePose(errors);
  if (!results.empty()) {
    s.epipolar_1 /= results.size();
    s.epipolar_3 /= results.size();
    s.correct_3 /= results.size();
    std::nth_element(rotations.begin(), rotations.begin() + rotations.size() / 2, rotations.end());
    s.median_rotation_deg = rotations[rotations.size() / 2];
  }
  return s;
}

struct MultiviewEvalOptions {
  // Scene folders: images/ and <cameras_folder>/NNNN.jpg.camera.
  std::vector<std::string> scenes;
  // SuperNCN checkpoints, each evaluated (empty: the installed model).
  std::vector<std::string> weights;
  // superncn_<preset> (with _refined), sift, akaze, orb_gms.
  std::vector<std::string> methods = {"superncn", "superncn_network", "sift"};
  // Camera and image folders inside each scene.
  std::string cameras_folder = "cameras", images_folder = "images";
  // Essential-matrix RANSAC threshold, evaluated pixels.
  double ransac_px = 1.0;
  // Random weights when none are given (tests only).
  bool allow_untrained = false;
  // The SuperNCN methods' options before their preset; its max_image_size also sizes the classical methods' images.
  SuperNCNMatcherOptions base = [] {
    SuperNCNMatcherOptions m;
    m.max_image_size = 640;
    return m;
  }();
  // Off unless asked for: the method names choose it (superncn_refined), so one run compares both.
  KeypointAdjustmentOptions refinement = NoRefinement();
  // Reconstruct each scene in this work folder instead ("": the pairs only).
  std::string reconstruct_dir;
};

void AddMultiviewEvalFlags(CLI::App* app, MultiviewEvalOptions* o) {
  app->add_option("--scene", o->scenes, "Scene folder: images/ and <cameras_folder>/NNNN.jpg.camera")->required();
  app->add_option("--cameras_folder", o->cameras_folder, "Camera folder inside each scene")->capture_default_str();
  app->add_option("--images_folder", o->images_folder,
                  "Image folder inside each scene (images_2048: entry-P10 at 2048x1365)")
      ->capture_default_str();
  app->add_option("--methods", o->methods, "superncn_<preset> (colmap_plugin/presets.h) | sift | akaze | orb_gms")
      ->capture_default_str();
  AddWeightsFlag(app, &o->weights);
  app->add_option("--ransac_px", o->ransac_px, "Essential-matrix RANSAC threshold, evaluated pixels")
      ->capture_default_str();
  AddAllowUntrainedFlag(app, &o->allow_untrained);
  AddMatcherFlags(app, &o->base);
  AddKeypointRefinementFlags(app, &o->refinement);
  app->add_option("--reconstruct_dir", o->reconstruct_dir,
                  "Also reconstruct each scene (superncn methods through the pipeline, sift as COLMAP's) in this work "
                  "folder and print the camera-centre error against the ground truth");
}

void PrintPoseRow(const std::string& scene_name, const std::string& label, const MultiviewSummary& s,
                  double seconds_per_pair) {
  std::printf(
      "| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.0f | %.3f | %.3f | %.0f | %.0f "
      "| %.2f |\n",
      scene_name.c_str(), label.c_str(), s.pose.num_pairs, s.pose.rotation_success[0], s.pose.rotation_success[1],
      s.pose.rotation_success[2], s.pose.rotation_success[3], s.pose.translation_success[0],
      s.pose.translation_success[1], s.median_rotation_deg, s.pose.mean_matches, s.epipolar_1, s.epipolar_3,
      s.correct_3, s.pose.mean_inliers, seconds_per_pair);
  std::fflush(stdout);
}

// Every pair of the scene through each method (and each checkpoint), a row each.
void EvaluatePairs(const MultiviewEvalOptions& o, const std::string& scene, const std::string& scene_name) {
  const auto pairs = LoadStrechaPairs(scene, scene_name, o.cameras_folder, o.images_folder);
  const auto report = [&](const std::string& label, EvalMethod* method) {
    const auto t0 = Clock::now();
    const auto results = RunPosePairs(pairs, scene_name, o.base.max_image_size, o.ransac_px, method);
    PrintPoseRow(scene_name, label, Summarise(results), SecondsSince(t0) / std::max<size_t>(pairs.size(), 1));
  };
  for (const auto& method : o.methods) {
    if (method.rfind("superncn", 0) != 0) {
      ClassicalOptions classical;
      classical.method = ClassicalMethodFromName(method);
      report(method, MakeClassicalMethod(classical).get());
      continue;
    }
    for (const auto& w : o.weights) {
      const std::string label =
          method + " (" + (w.empty() ? std::string("untrained") : fs::path(w).filename().string()) + ")";
      report(label, MakeNamedSuperNCNMethod(method, label, w, o.base, o.refinement, o.allow_untrained).get());
    }
  }
}

// The scene reconstructed by the pipeline (superncn, superncn_refined) and by COLMAP (sift), a row each.
void ReconstructScene(const MultiviewEvalOptions& o, const std::string& scene, const std::string& scene_name) {
  std::printf(
      "\n| scene | method | registered | 3D points | track length | reproj. err | centre err mean / median (m) "
      "| time (s) |\n|---|---|---|---|---|---|---|---|\n");
  const CollectionSpec spec{"multiview/" + scene_name, scene + "/" + o.images_folder, ImagePairing::kExhaustive, 3,
                            LoadStrechaCentres(scene, o.cameras_folder)};
  for (const auto& method : o.methods) {
    ReconstructionEvalOptions ro;
    ro.max_image_size = o.base.max_image_size;
    ro.weights = o.weights.front();
    ro.num_threads = o.base.num_threads;
    ro.matcher = o.base;
    std::string variant = method;
    ro.refinement = o.refinement;
    ro.refinement.enabled = StripSuffix("_refined", &variant) || o.refinement.enabled;
    if (variant != "superncn" && variant != "sift") continue;  // the pipeline has one superncn variant
    const std::string dir = o.reconstruct_dir + "/" + scene_name + "_" + method;
    const ReconstructionResult r =
        variant == "sift" ? ReconstructWithColmapSift(spec, dir, ro) : ReconstructWithSuperNCN(spec, dir, ro);
    std::printf("| %s | %s | %d/%d | %d | %.2f | %.2f | %.4f / %.4f | %.0f |\n", scene_name.c_str(), r.method.c_str(),
                r.registered, r.num_images, r.points, r.track_length, r.reprojection_error, r.centre_error_mean,
                r.centre_error_median, r.seconds);
    std::fflush(stdout);
  }
}

int Run(int argc, char** argv) {
  MultiviewEvalOptions o;
  CLI::App app{"Relative pose and epipolar precision on strecha-format scenes with ground-truth cameras."};
  AddMultiviewEvalFlags(&app, &o);
  CLI11_PARSE(app, argc, argv);
  if (o.weights.empty()) o.weights.push_back(DefaultWeightsPath());
  std::printf(
      "| scene | method | pairs | R<1 | R<2 | R<5 | R<10 | t<0.1 | t<0.25 | median R err | matches | "
      "epi<1px | epi<3px | correct@3 | inliers | s/pair |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& scene : o.scenes) {
    const std::string scene_name = fs::path(scene).lexically_normal().filename().string();
    if (o.reconstruct_dir.empty()) {
      EvaluatePairs(o, scene, scene_name);
    } else {
      ReconstructScene(o, scene, scene_name);
    }
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
