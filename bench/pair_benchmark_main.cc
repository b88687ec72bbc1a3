// superncn_pair_benchmark: time per stage and peak memory of SuperNCN on one image pair at several sizes, beside
// COLMAP's SIFT pipeline on the same pair. Prints a markdown table. Not a test: numbers depend on the machine.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "colmap_plugin/colmap_runner.h"
#include "util/subprocess.h"
#include "util/command_main.h"
#include "matcher/superncn_matcher.h"

namespace superncn {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double PeakRssGb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0 / 1024.0;  // KiB -> GiB
}

// COLMAP's SIFT: feature_extractor + exhaustive matching + verification of the two images, resized to `size`.
double ColmapSiftSeconds(const std::string& a, const std::string& b, int size, const std::string& work) {
  namespace fs = std::filesystem;
  fs::remove_all(work);
  fs::create_directories(work + "/images");
  for (const auto& [src, name] : {std::make_pair(a, "a.png"), std::make_pair(b, "b.png")}) {
    cv::Mat img = cv::imread(src, cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION);
    const double s = std::min(1.0, static_cast<double>(size) / std::max(img.cols, img.rows));
    cv::resize(img, img, cv::Size(), s, s, cv::INTER_AREA);
    cv::imwrite(work + "/images/" + name, img);
  }
  const double t0 = Now();
  const auto r1 = RunProcess({"colmap", "feature_extractor", "--database_path", work + "/db.db", "--image_path",
                              work + "/images", "--SiftExtraction.use_gpu", "0"});
  const auto r2 = RunProcess({"colmap", "exhaustive_matcher", "--database_path", work + "/db.db",
                              "--SiftMatching.use_gpu", "0"});
  if (r1.exit_code != 0 || r2.exit_code != 0) throw std::runtime_error("colmap SIFT failed:\n" + r1.Tail(5) + r2.Tail(5));
  return Now() - t0;
}

int Run(int argc, char** argv) {
  std::string image_a, image_b, weights, work = "/tmp/superncn_pair_benchmark";
  std::vector<int> sizes = {640, 1024, 1600};
  bool allow_untrained = false;
  int threads = 2;
  int adaptation_warps = SuperNCNMatcherOptions{}.keypoint_adaptation_warps;
  CLI::App app{"Time SuperNCN per stage on one pair at several sizes, beside COLMAP SIFT."};
  app.add_option("--image_a", image_a)->required();
  app.add_option("--image_b", image_b)->required();
  app.add_option("--sizes", sizes)->capture_default_str();
  app.add_option("--weights", weights);
  app.add_flag("--allow_untrained", allow_untrained);
  app.add_option("--num_threads", threads)->capture_default_str();
  app.add_option("--keypoint_adaptation_warps", adaptation_warps, "0: off")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const cv::Mat a = cv::imread(image_a, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
  const cv::Mat b = cv::imread(image_b, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
  if (a.empty() || b.empty()) {
    std::cerr << "error: cannot read the images\n";
    return EXIT_FAILURE;
  }
  std::printf("| size | network input | resize s | encoder s (2 images) | NC s | merge s | matches | peak RSS GB | COLMAP SIFT s | SuperNCN / SIFT |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (int size : sizes) {
    SuperNCNMatcherOptions o;
    o.max_image_size = size;
    o.num_threads = threads;
    o.keypoint_adaptation_warps = adaptation_warps;
    SuperNCNMatcher matcher(o, weights.empty() ? DefaultWeightsPath() : weights, allow_untrained);
    const ExtractedFeatures fa = matcher.Extract(a), fb = matcher.Extract(b);
    const MatchedKeypoints m = matcher.Match(fa, fb);
    const StageTimes& t = matcher.stage_times();
    const double total = t.resize + t.encoder + t.nc + t.merge;
    const double sift = ColmapSiftSeconds(image_a, image_b, size, work);
    std::printf("| %d | %dx%d | %.2f | %.2f | %.2f | %.2f | %zu | %.2f | %.2f | %.2f |\n", size, fa.transform.net_width,
                fa.transform.net_height, t.resize, t.encoder, t.nc, t.merge, m.matches.size(), PeakRssGb(), sift,
                total / sift);
    std::fflush(stdout);
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
