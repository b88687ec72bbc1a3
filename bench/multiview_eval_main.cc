// superncn_multiview_eval: the validation protocol on real 3D structure. Every pair of a strecha-format scene
// (images/ + cameras/ with ground-truth cameras, e.g. train/multiview/strecha_entry-P10) is matched by each method;
// prints relative-pose success (5-point RANSAC, as the pose protocol) and the matches' symmetric epipolar error under
// the ground-truth cameras: the share within 1 / 3 px, and the number within 3 px (true matches kept for COLMAP).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "bench/classical_features.h"
#include "bench/eval_method.h"
#include "bench/pose_eval.h"
#include "bench/reconstruction_eval.h"
#include "util/command_main.h"
#include "matcher/matcher_flags.h"
#include "colmap_plugin/match_pipeline_flags.h"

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

int Run(int argc, char** argv) {
  std::vector<std::string> scenes, weights_list;
  std::vector<std::string> methods = {"superncn", "superncn_no_lc", "sift"};
  std::string cameras_folder = "cameras", images_folder = "images";
  double ransac_px = 1.0;
  bool allow_untrained = false;
  SuperNCNMatcherOptions base;
  base.max_image_size = 640;
  CLI::App app{"Relative pose and epipolar precision on strecha-format scenes with ground-truth cameras."};
  app.add_option("--scene", scenes, "Scene folder: images/ and <cameras_folder>/NNNN.jpg.camera")->required();
  app.add_option("--cameras_folder", cameras_folder, "Camera folder inside each scene")->capture_default_str();
  app.add_option("--images_folder", images_folder, "Image folder inside each scene (images_2048: entry-P10 at 2048x1365)")
      ->capture_default_str();
  app.add_option("--methods", methods, "superncn variants (bench/eval_method.h) | sift | akaze | orb_gms")
      ->capture_default_str();
  app.add_option("--weights", weights_list, "SuperNCN checkpoints (each evaluated; default: the installed model)");
  app.add_option("--ransac_px", ransac_px, "Essential-matrix RANSAC threshold, evaluated pixels")->capture_default_str();
  app.add_flag("--allow_untrained", allow_untrained);
  AddMatcherFlags(&app, &base);
  // Off unless asked for: the method names choose it (superncn_refined), so one run compares both.
  KeypointRefinementOptions refinement = NoRefinement();
  AddKeypointRefinementFlags(&app, &refinement);
  std::string reconstruct_dir;
  app.add_option("--reconstruct_dir", reconstruct_dir,
                 "Also reconstruct each scene (superncn methods through the pipeline, sift as COLMAP's) in this work "
                 "folder and print the camera-centre error against the ground truth");
  CLI11_PARSE(app, argc, argv);
  if (weights_list.empty()) weights_list.push_back(DefaultWeightsPath());
  std::printf("| scene | method | pairs | R<1 | R<2 | R<5 | R<10 | t<0.1 | t<0.25 | median R err | matches | "
              "epi<1px | epi<3px | correct@3 | inliers | s/pair |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& scene : scenes) {
    const std::string scene_name = fs::path(scene).lexically_normal().filename().string();
    const auto pairs = LoadStrechaPairs(scene, scene_name, cameras_folder, images_folder);
    auto report = [&](const std::string& label, EvalMethod* method) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto results = RunPosePairs(pairs, scene_name, base.max_image_size, ransac_px, method);
      const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const MultiviewSummary s = Summarise(results);
      std::printf("| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.0f | %.3f | %.3f | %.0f | %.0f "
                  "| %.2f |\n",
                  scene_name.c_str(), label.c_str(), s.pose.num_pairs, s.pose.rotation_success[0],
                  s.pose.rotation_success[1], s.pose.rotation_success[2], s.pose.rotation_success[3],
                  s.pose.translation_success[0], s.pose.translation_success[1], s.median_rotation_deg,
                  s.pose.mean_matches, s.epipolar_1, s.epipolar_3, s.correct_3, s.pose.mean_inliers,
                  seconds / std::max<size_t>(pairs.size(), 1));
      std::fflush(stdout);
    };
    if (!reconstruct_dir.empty()) {
      std::printf("\n| scene | method | registered | 3D points | track length | reproj. err | centre err mean / median (m) "
                  "| time (s) |\n|---|---|---|---|---|---|---|---|\n");
      const CollectionSpec spec{"multiview/" + scene_name, scene + "/" + images_folder, ImagePairing::kExhaustive, 3,
                                LoadStrechaCentres(scene, cameras_folder)};
      for (const auto& method : methods) {
        ReconstructionEvalOptions ro;
        ro.max_image_size = base.max_image_size;
        ro.weights = weights_list.front();
        ro.num_threads = base.num_threads;
        std::string variant = method;
        ro.refinement = refinement;
        ro.refinement.enabled = StripRefinedSuffix(&variant) || refinement.enabled;
        if (variant != "superncn" && variant != "sift") continue;  // the pipeline has one superncn variant
        const std::string dir = reconstruct_dir + "/" + scene_name + "_" + method;
        const ReconstructionResult r =
            variant == "sift" ? ReconstructWithColmapSift(spec, dir, ro) : ReconstructWithSuperNCN(spec, dir, ro);
        std::printf("| %s | %s | %d/%d | %d | %.2f | %.2f | %.4f / %.4f | %.0f |\n", scene_name.c_str(), r.method.c_str(),
                    r.registered, r.num_images, r.points, r.track_length, r.reprojection_error, r.centre_error_mean,
                    r.centre_error_median, r.seconds);
        std::fflush(stdout);
      }
      continue;
    }
    for (const auto& method : methods) {
      if (method.rfind("superncn", 0) != 0) {
        ClassicalOptions o;
        o.method = ClassicalMethodFromName(method);
        report(method, MakeClassicalMethod(o).get());
        continue;
      }
      for (const auto& w : weights_list) {
        const std::string label = method + " (" + (w.empty() ? std::string("untrained") : fs::path(w).filename().string()) + ")";
        report(label, MakeNamedSuperNCNMethod(method, label, w, base, refinement, allow_untrained).get());
      }
    }
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
