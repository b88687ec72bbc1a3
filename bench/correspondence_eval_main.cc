// superncn_correspondence_eval: the wide-baseline validation protocol on train/multiview/magsac_pairs (scale,
// rotation and viewpoint changes; bench/correspondence_eval.h). Prints a markdown row per method (recall of the
// ground-truth correspondences under the F of its raw matches at 5 / 10 / 20 px, matches per pair, pairs lost) and,
// with --csv, a row per pair and method.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "bench/correspondence_eval.h"
#include "bench/eval_flags.h"
#include "bench/eval_method.h"
#include "colmap_plugin/match_pipeline_flags.h"
#include "colmap_plugin/matcher_flags.h"
#include "util/command_main.h"
#include "util/timer.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;

struct CorrespondenceEvalOptions {
  // magsac_pairs folder (fundamental/, homography/).
  std::string dir;
  // superncn_<preset> (with _refined or _search), sift, akaze, orb_gms, colmap_sift.
  std::vector<std::string> methods = {"superncn", "superncn_network", "sift", "colmap_sift"};
  // SuperNCN checkpoints, each evaluated (empty: the installed model).
  std::vector<std::string> weights;
  // A row per pair and method here ("": none).
  std::string csv_path;
  // colmap_sift's images and database.
  std::string work_dir = "correspondence_eval_work";
  // Random weights when none are given (tests only).
  bool allow_untrained = false;
  // The SuperNCN methods' options before their preset; max_image_size also sizes the classical methods' images.
  SuperNCNMatcherOptions base;
  // Off unless asked for: superncn_refined turns it on, so one run compares both.
  KeypointAdjustmentOptions refinement = NoRefinement();
};

std::unique_ptr<EvalMethod> MakeMethod(const CorrespondenceEvalOptions& o, const std::string& method,
                                       const std::string& weights, const std::string& label) {
  if (method.rfind("superncn", 0) != 0) return MakeBaselineMethod(method, o.work_dir, o.base.num_threads);
  return MakeNamedSuperNCNMethod(method, label, weights, o.base, o.refinement, o.allow_untrained);
}

int Run(int argc, char** argv) {
  CorrespondenceEvalOptions o;
  CLI::App app{
      "Wide-baseline matching on magsac_pairs: recall of the ground-truth correspondences under the F of "
      "each method's raw matches."};
  app.add_option("--dir", o.dir, "magsac_pairs folder (fundamental/, homography/)")->required();
  app.add_option("--methods", o.methods,
                 "superncn_<preset> (colmap_plugin/presets.h) | sift | akaze | orb_gms | colmap_sift")
      ->capture_default_str();
  AddWeightsFlag(&app, &o.weights);
  app.add_option("--csv", o.csv_path, "Write a row per pair and method here");
  app.add_option("--work_dir", o.work_dir, "Work folder of colmap_sift")->capture_default_str();
  AddAllowUntrainedFlag(&app, &o.allow_untrained);
  AddMatcherFlags(&app, &o.base);
  AddKeypointRefinementFlags(&app, &o.refinement);
  CLI11_PARSE(app, argc, argv);
  if (o.weights.empty()) o.weights.push_back(DefaultWeightsPath());
  const std::vector<CorrespondencePair> pairs = LoadCorrespondencePairs(o.dir);
  std::ofstream csv;
  if (!o.csv_path.empty()) {
    csv.open(o.csv_path);
    if (!csv) throw std::runtime_error(o.csv_path + ": cannot write");
    csv << "method,subset,pair,matches,inliers,recall_5,recall_10,recall_20\n";
  }
  std::printf("| method | pairs | recall @5 px | @10 px | @20 px | pairs < 0.5 @10 px | matches | s/pair |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const auto& method : o.methods) {
    const bool superncn = method.rfind("superncn", 0) == 0;
    for (const auto& w : superncn ? o.weights : std::vector<std::string>{""}) {
      const std::string label =
          superncn ? method + " (" + (w.empty() ? std::string("untrained") : fs::path(w).filename().string()) + ")"
                   : method;
      const auto t0 = Clock::now();
      const auto scores =
          RunCorrespondencePairs(pairs, "magsac_pairs", o.base.max_image_size, MakeMethod(o, method, w, label).get());
      const CorrespondenceSummary s = SummariseCorrespondences(scores);
      std::printf("| %s | %d | %.3f | %.3f | %.3f | %d | %.0f | %.2f |\n", label.c_str(), s.num_pairs, s.mean_recall[0],
                  s.mean_recall[1], s.mean_recall[2], s.pairs_below_half, s.mean_matches,
                  SecondsSince(t0) / std::max(s.num_pairs, 1));
      std::fflush(stdout);
      for (size_t i = 0; csv.is_open() && i < pairs.size(); ++i) {
        csv << '"' << label << "\"," << pairs[i].subset << ',' << pairs[i].name << ',' << scores[i].num_matches << ','
            << scores[i].num_inliers << ',' << scores[i].recall[0] << ',' << scores[i].recall[1] << ','
            << scores[i].recall[2] << '\n';
      }
    }
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
