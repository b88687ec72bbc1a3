// superncn_homography_eval: the cross-condition homography protocol for SuperNCN and the classical baselines.
// --set webcam:<folder> (day-vs-night pairs of a static camera), --set photos:<list file> (photos vs. their own
// synthetic-night warp) or --set photos_warp:<list file> (photos vs. their own warp). Prints a markdown table.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "bench/classical_features.h"
#include "bench/eval_method.h"
#include "bench/homography_eval.h"
#include "colmap_plugin/image_reader.h"
#include "matcher/command_main.h"
#include "matcher/superncn_matcher.h"

namespace superncn {
namespace {

int Run(int argc, char** argv) {
  std::vector<std::string> sets, weights_list;
  std::vector<std::string> methods = {"superncn", "superncn_cell_centres", "sift", "akaze", "orb_gms"};
  HomographyPairsOptions pairs_options;
  bool allow_untrained = false;
  float keypoint_threshold = SuperNCNMatcherOptions{}.keypoint_threshold;
  float min_cell_score = SuperNCNMatcherOptions{}.min_cell_score;
  float merge_max_ratio = SuperNCNMatcherOptions{}.merge_max_ratio;
  CLI::App app{"Cross-condition homography benchmark."};
  app.add_option("--set", sets, "webcam:<folder> | photos:<image list> (vs own warp + synthetic night) | photos_warp:<image list> (vs own warp)")->required();
  app.add_option("--methods", methods)->capture_default_str();
  app.add_option("--weights", weights_list, "SuperNCN checkpoints (each evaluated; default: the installed model)");
  app.add_option("--max_image_size", pairs_options.max_image_size)->capture_default_str();
  app.add_option("--max_pairs", pairs_options.max_pairs)->capture_default_str();
  app.add_option("--seed", pairs_options.seed)->capture_default_str();
  app.add_flag("--allow_untrained", allow_untrained);
  app.add_option("--keypoint_threshold", keypoint_threshold)->capture_default_str();
  std::string keypoint_refinement = SuperNCNMatcherOptions{}.keypoint_refinement;
  app.add_option("--keypoint_refinement", keypoint_refinement, "none | parabola | centroid")->capture_default_str();
  int keypoint_nms_radius = SuperNCNMatcherOptions{}.keypoint_nms_radius;
  app.add_option("--keypoint_nms_radius", keypoint_nms_radius, "0: quadrant argmax")->capture_default_str();
  int keypoint_adaptation_warps = SuperNCNMatcherOptions{}.keypoint_adaptation_warps;
  app.add_option("--keypoint_adaptation_warps", keypoint_adaptation_warps, "0: off")->capture_default_str();
  app.add_option("--min_cell_score", min_cell_score)->capture_default_str();
  app.add_option("--merge_max_ratio", merge_max_ratio)->capture_default_str();
  LocalConsistencyOptions local_consistency = SuperNCNMatcherOptions{}.local_consistency;
  app.add_option("--local_consistency_px", local_consistency.max_residual, "0: off")->capture_default_str();
  app.add_option("--local_consistency_neighbours", local_consistency.num_neighbours)->capture_default_str();
  app.add_option("--local_consistency_radius", local_consistency.radius)->capture_default_str();
  app.add_option("--local_consistency_min_support", local_consistency.min_support)->capture_default_str();
  app.add_option("--local_consistency_hypotheses", local_consistency.num_hypotheses)->capture_default_str();
  float guided_min_similarity = SuperNCNMatcherOptions{}.guided_min_similarity;
  app.add_option("--guided_min_similarity", guided_min_similarity, "> 1: off")->capture_default_str();
  bool print_pairs = false;
  app.add_flag("--print_pairs", print_pairs, "a line per pair (SuperNCN methods)");
  CLI11_PARSE(app, argc, argv);
  if (weights_list.empty()) weights_list.push_back(DefaultWeightsPath());
  std::printf("| set | method | pairs | H err<3px | <5px | <10px | MMA@3 | MMA@5 | MMA@10 | matches | rep@3 | s/pair |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& set : sets) {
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
    for (const auto& method : methods) {
      auto report = [&](const std::string& label, const HomographyMetrics& m) {
        std::printf("| %s | %s | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.0f | %.3f | %.2f |\n", set.c_str(),
                    label.c_str(), m.num_pairs, m.success_3, m.success_5, m.success_10, m.precision.at(3),
                    m.precision.at(5), m.precision.at(10), m.mean_matches, m.repeatability_3, m.seconds_per_pair);
        std::fflush(stdout);
      };
      if (method.rfind("superncn", 0) == 0) {
        for (const auto& w : weights_list) {
          const std::string label =
              method + " (" + (w.empty() ? std::string("untrained") : w.substr(w.find_last_of('/') + 1)) + ")";
          SuperNCNMatcherOptions o;
          o.max_image_size = pairs_options.max_image_size;
          o.keypoint_threshold = keypoint_threshold;
          o.keypoint_refinement = keypoint_refinement;
          o.keypoint_nms_radius = keypoint_nms_radius;
          o.keypoint_adaptation_warps = keypoint_adaptation_warps;
          o.min_cell_score = min_cell_score;
          o.merge_max_ratio = merge_max_ratio;
          o.local_consistency = local_consistency;
          o.guided_min_similarity = guided_min_similarity;
          if (method == "superncn_cell_centres") o.keypoint_mode = "cell_centres";
          if (method == "superncn_coarse") o.merge_descriptor = "coarse";
          if (method == "superncn_radius0") o.neighbour_radius = 0;
          // superncn_no_nc is the paper's SuperPoint+KNN (raw mutual NN); superncn_no_nc_lc keeps the filter.
          if (method == "superncn_no_lc" || method == "superncn_no_nc") o.local_consistency.max_residual = 0;
          if (w.empty() && !allow_untrained) throw std::invalid_argument("no trained weights (pass --weights)");
          const auto superncn = MakeSuperNCNMethod(label, w, o, method.rfind("superncn_no_nc", 0) != 0, allow_untrained);
          std::vector<HomographyPairResult> per_pair;
          report(label, EvaluateHomography(set, pairs, superncn.get(), &per_pair));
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
        report(method, EvaluateHomography(set, pairs, classical.get()));
      }
    }
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
