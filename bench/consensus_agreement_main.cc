// superncn_consensus_agreement: how often sparse NC finds the dense path's mutual cell matches, on consecutive pairs
// of the given images, with the time of each. Prints a markdown table. Not a test: a measurement for the model card.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <stdexcept>
#include <tuple>

#include "bench/eval_flags.h"
#include "colmap_db/image_integrity.h"
#include "matcher/sparse_consensus.h"
#include "matcher/superncn_matcher.h"
#include "matcher/superncn_model.h"
#include "util/command_main.h"
#include "util/timer.h"

namespace superncn {
namespace {

// The NC input of one image: [1, C, H/16, W/16].
torch::Tensor Descriptors16(SuperNCNMatcher& matcher, const std::string& path) {
  const cv::Mat gray = DecodeImage(path, ImageColour::kGray);
  FeatureArrays f = SuperNCNMatcher::ToArrays(matcher.Extract(gray));
  return torch::from_blob(f.descriptors_16.data(), {1, f.descriptor_channels, f.cells_h, f.cells_w}, torch::kFloat)
      .clone();
}

using CellPair = std::tuple<int, int, int, int>;

std::set<CellPair> Cells(const std::vector<CellMatch>& matches) {
  std::set<CellPair> cells;
  for (const CellMatch& m : matches) cells.insert({m.a_row, m.a_col, m.b_row, m.b_col});
  return cells;
}

// The better-scoring half of the matches.
std::set<CellPair> ConfidentHalf(std::vector<CellMatch> matches) {
  std::sort(matches.begin(), matches.end(), [](const CellMatch& x, const CellMatch& y) { return x.score > y.score; });
  matches.resize(matches.size() / 2);
  return Cells(matches);
}

int Run(int argc, char** argv) {
  std::vector<std::string> images;
  std::string weights;
  int size = 1024, threads = 2;
  std::vector<int> neighbours = {10};
  CLI::App app{"Sparse vs dense neighbourhood consensus: agreement of the mutual cell matches on consecutive pairs."};
  app.add_option("--images", images, "Images; pairs are consecutive ones")->required();
  AddWeightsFlag(&app, &weights);
  app.add_option("--max_image_size", size)->capture_default_str();
  app.add_option("--consensus_neighbours", neighbours, "k values of the sparse path")->capture_default_str();
  AddThreadsFlag(&app, &threads);
  CLI11_PARSE(app, argc, argv);
  if (images.size() < 2) throw std::invalid_argument("--images needs at least two images");
  if (weights.empty()) weights = DefaultWeightsPath();
  SuperNCNMatcherOptions o;
  o.max_image_size = size;
  o.num_threads = threads;
  o.keypoint_mode = KeypointMode::kCellCentres;  // only the descriptor map is needed
  SuperNCNMatcher matcher(o, weights, /*allow_untrained=*/false);
  LoadedModel model = LoadCheckpoint(weights);
  model.model->eval();
  torch::NoGradGuard no_grad;
  std::printf(
      "| pair | cells | k | dense cell matches | sparse cell matches | dense found by sparse | sparse in dense | "
      "dense matches at sparse sites | dense's better half found | dense NC s | k-NN s | sparse NC s | sites |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::vector<double> found_share(neighbours.size(), 0.0);
  for (size_t i = 0; i + 1 < images.size(); ++i) {
    const torch::Tensor dA = Descriptors16(matcher, images[i]), dB = Descriptors16(matcher, images[i + 1]);
    auto t0 = std::chrono::steady_clock::now();
    const std::vector<CellMatch> dense_matches = MutualCellMatches(ConsensusCorrelation(model.model->nc, dA, dB), 0);
    const std::set<CellPair> dense = Cells(dense_matches), confident = ConfidentHalf(dense_matches);
    const double dense_s = SecondsSince(t0);
    for (size_t j = 0; j < neighbours.size(); ++j) {
      SparseConsensusOptions so;
      so.num_neighbours = neighbours[j];
      t0 = std::chrono::steady_clock::now();
      SparseVolume v = KnnCorrelation(dA, dB, so);
      const double knn_s = SecondsSince(t0);
      t0 = std::chrono::steady_clock::now();
      v = SparseConsensus(model.model->nc, std::move(v), so.block_sites);
      const std::set<CellPair> sparse = Cells(SparseMutualCellMatches(v, 0));
      const double sparse_s = SecondsSince(t0);
      size_t common = 0, reachable = 0, common_confident = 0;
      for (const CellPair& c : sparse) common += dense.count(c), common_confident += confident.count(c);
      {
        std::set<int64_t> sites;  // a * cells_b + b
        const torch::Tensor keys = (v.a * v.cells_b() + v.b).contiguous();
        sites.insert(keys.data_ptr<int64_t>(), keys.data_ptr<int64_t>() + keys.numel());
        for (const auto& [ar, ac, br, bc] : dense)
          reachable += sites.count((ar * v.wA + ac) * v.cells_b() + br * v.wB + bc);
      }
      const double found = dense.empty() ? 1.0 : static_cast<double>(common) / dense.size();
      found_share[j] += found;
      std::printf("| %zu-%zu | %lldx%lld | %d | %zu | %zu | %.3f | %.3f | %.3f | %.3f | %.2f | %.3f | %.3f | %lld |\n",
                  i, i + 1, static_cast<long long>(dA.size(2)), static_cast<long long>(dA.size(3)), neighbours[j],
                  dense.size(), sparse.size(), found,
                  sparse.empty() ? 1.0 : static_cast<double>(common) / sparse.size(),
                  dense.empty() ? 1.0 : static_cast<double>(reachable) / dense.size(),
                  confident.empty() ? 1.0 : static_cast<double>(common_confident) / confident.size(), dense_s, knn_s,
                  sparse_s, static_cast<long long>(v.size()));
      std::fflush(stdout);
    }
  }
  for (size_t j = 0; j < neighbours.size(); ++j) {
    std::printf("\nk = %d: mean share of the dense cell matches found by sparse NC: %.3f over %zu pairs\n",
                neighbours[j], found_share[j] / (images.size() - 1), images.size() - 1);
  }
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
