// superncn_pair_benchmark: time per stage and peak memory of SuperNCN on one image pair at several sizes, beside
// COLMAP's SIFT pipeline on the same pair. Prints a markdown table. Not a test: numbers depend on the machine.
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <vector>

#include "bench/eval_flags.h"
#include "colmap_db/colmap_runner.h"
#include "colmap_db/image_integrity.h"
#include "matcher/superncn_matcher.h"
#include "matcher/superncn_model.h"
#include "util/choice_flag.h"
#include "util/command_main.h"
#include "util/subprocess.h"
#include "util/timer.h"

namespace superncn {
namespace {

// Match() runs per pair, timed as the median of this many runs.
constexpr int kPairRepetitions = 3;

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double PeakRssGb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0 / 1024.0;  // KiB -> GiB
}

struct SiftSeconds {
  double extract = 0, match = 0;  // feature_extractor (both images), exhaustive_matcher (the pair, with verification)
};

// COLMAP's SIFT on the two images, resized to `size`.
SiftSeconds ColmapSift(const std::string& a, const std::string& b, int size, const std::string& work) {
  namespace fs = std::filesystem;
  fs::remove_all(work);
  fs::create_directories(work + "/images");
  for (const auto& [src, name] : {std::make_pair(a, "a.png"), std::make_pair(b, "b.png")}) {
    cv::Mat img = DecodeImage(src, ImageColour::kBgr);
    const double s = std::min(1.0, static_cast<double>(size) / std::max(img.cols, img.rows));
    cv::resize(img, img, cv::Size(), s, s, cv::INTER_AREA);
    cv::imwrite(work + "/images/" + name, img);
  }
  SiftSeconds t;
  double t0 = Now();
  const auto r1 = RunProcess({"colmap", "feature_extractor", "--database_path", work + "/db.db", "--image_path",
                              work + "/images", "--SiftExtraction.use_gpu", "0"});
  t.extract = Now() - t0;
  t0 = Now();
  const auto r2 =
      RunProcess({"colmap", "exhaustive_matcher", "--database_path", work + "/db.db", "--SiftMatching.use_gpu", "0"});
  t.match = Now() - t0;
  if (r1.exit_code != 0 || r2.exit_code != 0)
    throw std::runtime_error("colmap SIFT failed:\n" + r1.Tail(5) + r2.Tail(5));
  return t;
}

// Median wall time of `f` over `repeats` calls after one warm-up call.
template <typename F>
double MedianSeconds(int repeats, F&& f) {
  f();
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const double t0 = Now();
    f();
    t.push_back(Now() - t0);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

// Downsampling of a conv of the feature network by its module name (the encoder's blocks, the two decoders).
int ScaleOf(const std::string& name) {
  for (const auto& [prefix, scale] : std::vector<std::pair<std::string, int>>{{"encoder.conv1", 1},
                                                                              {"encoder.conv2", 2},
                                                                              {"encoder.conv3", 4},
                                                                              {"encoder.conv4", 8},
                                                                              {"keypoint_decoder", 8},
                                                                              {"descriptor_decoder", 16}}) {
    if (name.rfind(prefix, 0) == 0) return scale;
  }
  throw std::runtime_error("no scale known for conv " + name);
}

// Where the encoder's time goes at one size: the whole network (no keypoint adaptation) against its convolutions run
// alone with the same shapes, and the machine's GEMM and 3x3-conv throughput measured here.
void PrintThroughput(const std::string& weights, int size, int threads) {
  at::set_num_threads(threads);
  torch::NoGradGuard no_grad;
  LoadedModel loaded = LoadCheckpoint(weights);
  FeatureNetwork net = loaded.model->features;
  net->eval();
  const ResizeTransform t = MakeResizeTransform(size, size * 2 / 3, size);
  const int64_t W = t.net_width, H = t.net_height;
  const torch::Tensor image = torch::rand({1, 1, H, W});
  const double unfolded_s = MedianSeconds(3, [&] { net->forward(image); });
  net->FoldBatchNormForInference();  // as the matcher runs it
  const double network_s = MedianSeconds(3, [&] { net->forward(image); });
  double conv_s = 0, gflop = 0, stem_s = 0, stem_gflop = 0;
  for (const auto& item : net->named_modules("", false)) {
    const auto* conv = item.value()->as<torch::nn::Conv2d>();
    if (!conv) continue;
    const torch::Tensor& w = conv->weight;  // [Cout, Cin, k, k]
    const int s = ScaleOf(item.key());
    const torch::Tensor x = torch::rand({1, w.size(1), H / s, W / s});
    const int pad = static_cast<int>(w.size(2) / 2);
    const double seconds = MedianSeconds(3, [&] { torch::conv2d(x, w, conv->bias, 1, pad); });
    const double conv_gflop = 2.0 * w.numel() * (H / s) * (W / s) / 1e9;
    conv_s += seconds;
    gflop += conv_gflop;
    if (s == 1) stem_s += seconds, stem_gflop += conv_gflop;  // the full-resolution stem
  }
  const torch::Tensor m = torch::rand({2048, 2048});
  const double gemm = 2.0 * 2048 * 2048 * 2048 / 1e9 / MedianSeconds(3, [&] { m.mm(m); });
  const torch::Tensor x = torch::rand({1, 64, 480, 640}), w = torch::rand({64, 64, 3, 3});
  const double conv_ref =
      2.0 * 64 * 64 * 9 * 480 * 640 / 1e9 / MedianSeconds(3, [&] { torch::conv2d(x, w, {}, 1, 1); });
  std::printf("| %lldx%lld | %.1f | %.2f | %.2f | %.1f | %.2f | %.1f | %.1f | %.1f | %.2f | %.0f %% / %.0f %% |\n",
              static_cast<long long>(W), static_cast<long long>(H), gflop, unfolded_s, network_s, gflop / network_s,
              conv_s, gflop / conv_s, conv_ref, gemm, gflop / network_s / conv_ref, 100 * stem_gflop / gflop,
              100 * stem_s / conv_s);
}

int Run(int argc, char** argv) {
  std::string image_a, image_b, weights, work = "/tmp/superncn_pair_benchmark";
  std::vector<int> sizes = {640, 1024};
  bool allow_untrained = false, header = true;
  std::string consensus = "sparse";
  int threads = 2;
  int adaptation_warps = SuperNCNMatcherOptions{}.keypoint_adaptation_warps;
  CLI::App app{"Time SuperNCN per stage on one pair at several sizes, beside COLMAP SIFT."};
  app.add_option("--image_a", image_a)->required();
  app.add_option("--image_b", image_b)->required();
  app.add_option("--sizes", sizes)->capture_default_str();
  AddWeightsFlag(&app, &weights);
  AddAllowUntrainedFlag(&app, &allow_untrained);
  AddThreadsFlag(&app, &threads);
  app.add_option("--keypoint_adaptation_warps", adaptation_warps, "0: off")->capture_default_str();
  KeypointDetector detector = SuperNCNMatcherOptions{}.keypoint_detector;
  AddChoiceFlag(&app, "--keypoint_detector", &detector, KeypointDetectorChoices(), "Keypoint map", "");
  app.add_option("--consensus", consensus, "sparse | dense")->capture_default_str();
  int sift_features = 0;
  app.add_option("--sift_max_features", sift_features, "Also SIFT inside the matcher (0: off)")->capture_default_str();
  app.add_flag("!--no_header", header, "Rows only (bench/pair_benchmark.sh runs one size per process)");
  bool throughput = false;
  app.add_flag("--throughput", throughput, "Instead: the encoder's throughput against this machine's GEMM and conv");
  CLI11_PARSE(app, argc, argv);
  if (throughput) {
    if (header) {
      std::printf(
          "| network input (3:2) | conv GFLOP | network s, BatchNorm unfolded | network s (no adaptation) | "
          "network GFLOP/s | its convs alone s | convs alone GFLOP/s | 3x3 conv 64-64 480x640 GFLOP/s | "
          "GEMM 2048 GFLOP/s | network / conv reference | stem (conv1a/b): share of GFLOP / of the convs' time |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n");
    }
    for (int size : sizes) PrintThroughput(weights.empty() ? DefaultWeightsPath() : weights, size, threads);
    return EXIT_SUCCESS;
  }
  if (header) {
    std::printf(
        "| size | NC | network input | decode+resize s (2 images) | encoder s (2 images) | k-NN s | NC s | merge s | "
        "per pair s | matches | peak RSS GB | SIFT extract s (2 images) | SIFT match s | SuperNCN / SIFT per "
        "image | per pair | total |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  }
  for (int size : sizes) {
    SuperNCNMatcherOptions o;
    o.max_image_size = size;
    o.num_threads = threads;
    o.keypoint_adaptation_warps = adaptation_warps;
    o.keypoint_detector = detector;
    o.consensus = ParseConsensusMode(consensus);
    o.sift_max_features = sift_features;
    SuperNCNMatcher matcher(o, weights.empty() ? DefaultWeightsPath() : weights, allow_untrained);
    const double t0 = Now();
    const cv::Mat a = DecodeImage(image_a, ImageColour::kGray);
    const cv::Mat b = DecodeImage(image_b, ImageColour::kGray);
    const double decode = Now() - t0;
    const ExtractedFeatures fa = matcher.Extract(a), fb = matcher.Extract(b);
    const StageTimes extracted = matcher.stage_times();
    // The per-pair stages: the repetition with the median total (a collection matches many pairs, not one cold).
    std::vector<StageTimes> repetitions;
    MatchedKeypoints m;
    for (int r = 0; r < kPairRepetitions; ++r) {
      const StageTimes before = matcher.stage_times();
      m = matcher.Match(fa, fb);
      const StageTimes& after = matcher.stage_times();
      repetitions.push_back({0, 0, after.search - before.search, after.nc - before.nc, after.merge - before.merge,
                             after.sift - before.sift});
    }
    std::sort(repetitions.begin(), repetitions.end(), [](const StageTimes& x, const StageTimes& y) {
      return x.search + x.nc + x.merge + x.sift < y.search + y.nc + y.merge + y.sift;
    });
    StageTimes t = repetitions[kPairRepetitions / 2];
    t.resize = extracted.resize;
    t.encoder = extracted.encoder;
    // With --sift_max_features, SIFT's extraction counts with the encoder's, its matching with the pair's.
    t.encoder += extracted.sift;
    const double per_image = decode + t.resize + t.encoder, per_pair = t.search + t.nc + t.merge + t.sift;
    const SiftSeconds sift = ColmapSift(image_a, image_b, size, work);
    std::printf(
        "| %d | %s | %dx%d | %.2f | %.2f | %.3f | %.3f | %.3f | %.3f | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f "
        "|\n",
        size, consensus.c_str(), fa.transform.net_width, fa.transform.net_height, decode + t.resize, t.encoder,
        t.search, t.nc, t.merge, per_pair, m.matches.size(), PeakRssGb(), sift.extract, sift.match,
        per_image / sift.extract, per_pair / sift.match, (per_image + per_pair) / (sift.extract + sift.match));
    std::fflush(stdout);
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
