// superncn_homography_eval: the cross-condition homography protocol for SuperNCN and the classical baselines.
// --set webcam:<folder> (day-vs-night pairs of a static camera), --set photos:<list file> (photos vs. their own
// synthetic-night warp) or --set photos_warp:<list file> (photos vs. their own warp). Prints a markdown table and,
// against another run's per-pair file, a paired one (the pairs each solves within 3 px, with a sign test).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <stdexcept>

#include "bench/classical_features.h"
#include "bench/eval_flags.h"
#include "bench/eval_method.h"
#include "bench/homography_eval.h"
#include "colmap_plugin/match_pipeline_flags.h"
#include "colmap_plugin/matcher_flags.h"
#include "matcher/superncn_matcher.h"
#include "util/command_main.h"
#include "util/image_files.h"

namespace superncn {
namespace {

int Run(int argc, char** argv) {
  std::vector<std::string> sets, weights_list;
  std::vector<std::string> methods = {"superncn", "superncn_network", "superncn_cell_centres", "sift",
                                      "akaze",    "orb_gms"};
  HomographyPairsOptions pairs_options;
  bool allow_untrained = false;
  CLI::App app{"Cross-condition homography benchmark."};
  app.add_option("--set", sets,
                 "webcam:<folder> | photos:<image list> (vs own warp + synthetic night) | photos_warp:<image list> (vs "
                 "own warp)")
      ->required();
  app.add_option("--methods", methods)->capture_default_str();
  AddWeightsFlag(&app, &weights_list);
  SuperNCNMatcherOptions base;  // the SuperNCN methods' options; --max_image_size also sizes the pairs
  base.max_image_size = pairs_options.max_image_size;
  AddMatcherFlags(&app, &base);
  // Off unless asked for: the method names choose it (superncn_refined), so one run compares both.
  KeypointAdjustmentOptions refinement = NoRefinement();
  AddKeypointRefinementFlags(&app, &refinement);
  app.add_option("--max_pairs", pairs_options.max_pairs)->capture_default_str();
  app.add_option("--draws", pairs_options.draws, "independent warps (and nights) of each photo of a photos set")
      ->capture_default_str();
  app.add_option("--seed", pairs_options.seed)->capture_default_str();
  std::string pairs_tsv, baseline_pairs_tsv;
  app.add_option("--pairs_tsv", pairs_tsv, "write every method's per-pair results here (tab-separated)");
  app.add_option("--baseline_pairs_tsv", baseline_pairs_tsv,
                 "another run's --pairs_tsv: each method against the same method there, pair by pair (H<3)");
  AddAllowUntrainedFlag(&app, &allow_untrained);
  bool print_pairs = false;
  app.add_flag("--print_pairs", print_pairs, "a line per pair (SuperNCN methods)");
  CLI11_PARSE(app, argc, argv);
  pairs_options.max_image_size = base.max_image_size;
  pairs_options.Check();
  if (weights_list.empty()) weights_list.push_back(DefaultWeightsPath());
  // Read before the first pair is matched, so a bad baseline file costs nothing.
  std::map<PairResultsKey, std::vector<HomographyPairResult>> baseline;
  if (!baseline_pairs_tsv.empty()) baseline = ReadPairResults(baseline_pairs_tsv);
  std::ofstream pairs_out;
  if (!pairs_tsv.empty()) {
    pairs_out.open(pairs_tsv);
    if (!pairs_out) throw std::runtime_error(pairs_tsv + ": cannot write");
  }
  std::vector<std::string> comparisons;  // the paired table's rows, printed after the main table
  std::printf(
      "| set | method | pairs | H err<3px | <5px | <10px | MMA@1 | MMA@3 | MMA@5 | MMA@10 | matches | rep@3 | s/pair "
      "|\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& set : sets) {
    const std::string set_name = CanonicalSetName(set);  // as the baseline's file names it
    std::vector<HomographyPair> pairs;
    if (set.rfind("webcam:", 0) == 0) {
      pairs = MakeWebcamDayNightPairs(set.substr(7), pairs_options);
    } else if (set.rfind("photos:", 0) == 0) {
      pairs = MakePhotoWarpPairs(ReadImageList(set.substr(7)), pairs_options, /*with_night=*/true);
    } else if (set.rfind("photos_warp:", 0) == 0) {
      pairs = MakePhotoWarpPairs(ReadImageList(set.substr(12)), pairs_options, /*with_night=*/false);
    } else {
      std::cerr << "error: --set " << set << " is not webcam:<folder>, photos:<list> or photos_warp:<list>\n";
      return EXIT_FAILURE;
    }
    for (const auto& [key, base_pairs] : baseline) {  // before the first pair is matched
      if (key.set != set_name) continue;
      bool same = base_pairs.size() == pairs.size();
      for (size_t i = 0; same && i < pairs.size(); ++i) same = base_pairs[i].name == pairs[i].name;
      if (!same) {
        throw std::runtime_error(baseline_pairs_tsv + ": " + key.label + " on " + set +
                                 " has other pairs than this run (another --max_pairs, --draws or --seed?)");
      }
    }
    for (const auto& method : methods) {
      auto report = [&](const std::string& label, const HomographyMetrics& m,
                        const std::vector<HomographyPairResult>& per_pair) {
        if (pairs_out.is_open()) WritePairResults(pairs_out, set_name, method, label, per_pair);
        bool compared = false;
        for (const auto& [key, base_pairs] : baseline) {
          if (key.set != set_name || key.method != method) continue;
          compared = true;
          const PairedOutcome o = ComparePairs(base_pairs, per_pair, 3.0);
          char row[2048];
          std::snprintf(row, sizeof(row), "| %s | %s | %s | %d | %d -> %d | %d | %d | %d | %d | %.3f |\n", set.c_str(),
                        label.c_str(), key.label.c_str(), m.num_pairs, o.both + o.only_baseline,
                        o.both + o.only_candidate, o.both, o.only_baseline, o.only_candidate, o.neither, o.p_value);
          comparisons.push_back(row);
        }
        if (!baseline.empty() && !compared) {
          std::cerr << "warning: " << baseline_pairs_tsv << " has no " << method << " on " << set_name
                    << ": no paired row for it\n";
        }
        std::printf("| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f | %.3f | %.2f |\n",
                    set.c_str(), label.c_str(), m.num_pairs, m.success_3, m.success_5, m.success_10, m.precision.at(1),
                    m.precision.at(3), m.precision.at(5), m.precision.at(10), m.mean_matches, m.repeatability_3,
                    m.seconds_per_pair);
        std::fflush(stdout);
      };
      if (method.rfind("superncn", 0) == 0) {
        for (const auto& w : weights_list) {
          const std::string label =
              method + " (" + (w.empty() ? std::string("untrained") : w.substr(w.find_last_of('/') + 1)) + ")";
          const auto superncn = MakeNamedSuperNCNMethod(method, label, w, base, refinement, allow_untrained);
          std::vector<HomographyPairResult> per_pair;
          report(label, EvaluateHomography(set, pairs, superncn.get(), &per_pair), per_pair);
          if (print_pairs) {
            for (const auto& r : per_pair) {
              std::printf("|   %s | corner error %.2f px | %d matches | MMA@3 %.3f |\n", r.name.c_str(), r.corner_error,
                          r.num_matches, r.precision_3);
            }
          }
        }
      } else {
        ClassicalOptions o;
        o.method = ClassicalMethodFromName(method);
        const auto classical = MakeClassicalMethod(o);
        std::vector<HomographyPairResult> per_pair;
        report(method, EvaluateHomography(set, pairs, classical.get(), &per_pair), per_pair);
      }
    }
  }
  if (!comparisons.empty()) {
    std::printf(
        "\n| set | method | baseline | pairs | H<3 baseline -> method | both | only baseline | only method | neither | "
        "sign test p |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& row : comparisons) std::printf("%s", row.c_str());
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
