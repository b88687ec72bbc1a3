// superncn_retrieval_eval: scores retrieval pairs from a features file of superncn_colmap_match, for every pooling.
//  - by scene labels (pooled names "<scene>__<file>"): mean average precision and precision@5;
//  - with --database_path of an exhaustive run over the same images: the share of the pairs that verification kept
//    (>= --min_inliers) that retrieval@K finds, for each K.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <map>

#include "bench/retrieval_eval.h"
#include "colmap_db/database.h"
#include "colmap_db/pairs.h"
#include "colmap_plugin/feature_files.h"
#include "matcher/global_descriptor.h"
#include "util/command_main.h"

namespace superncn {

int RunRetrievalEval(int argc, char** argv) {
  std::string features_path, database_path;
  std::vector<int> ks = {5, 10, 20};
  int min_inliers = 15;
  CLI::App app{"Score retrieval pairs by scene labels and against the pairs an exhaustive run verified."};
  app.add_option("--features_path", features_path, "Features file of superncn_colmap_match")->required();
  app.add_option("--database_path", database_path, "Database of an exhaustive run over the same images");
  app.add_option("--k", ks, "Neighbours per image")->capture_default_str();
  app.add_option("--min_inliers", min_inliers, "A verified pair has at least this many inliers")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const FeaturesFile file(features_path, ReadFileStamp(features_path), /*writable=*/false);
  const std::vector<std::string> names(file.names().begin(), file.names().end());
  std::vector<std::string> labels;
  for (const auto& n : names) labels.push_back(SceneOfPooledName(n));
  std::vector<std::vector<float>> maps;
  std::vector<std::vector<int>> dims(names.size());
  for (size_t i = 0; i < names.size(); ++i) maps.push_back(file.ReadDescriptorMap(names[i], &dims[i]));

  std::set<std::pair<int, int>> verified;
  if (!database_path.empty()) {
    const Database db = Database::Open(database_path, Database::Mode::kReadOnly);
    std::map<std::string, image_t> ids;
    for (const auto& image : db.ReadAllImages()) ids[image.name] = image.image_id;
    for (size_t i = 0; i < names.size(); ++i) {
      for (size_t j = i + 1; j < names.size(); ++j) {
        if (!ids.count(names[i]) || !ids.count(names[j])) continue;
        const auto g = db.ReadTwoViewGeometry(ids[names[i]], ids[names[j]]);
        if (g && static_cast<int>(g->inlier_matches.size()) >= min_inliers) verified.insert({int(i), int(j)});
      }
    }
  }
  std::cout << names.size() << " images, " << std::set<std::string>(labels.begin(), labels.end()).size() << " scenes"
            << (database_path.empty()
                    ? ""
                    : ", " + std::to_string(verified.size()) + " pairs verified by the exhaustive run")
            << "\n\n| pooling | mAP | P@5 |";
  for (int k : ks) std::cout << " recall@" << k << " (pairs) |";
  std::cout << "\n|---|---|---|";
  for (size_t i = 0; i < ks.size(); ++i) std::cout << "---|";
  std::cout << "\n" << std::fixed << std::setprecision(3);
  for (const GlobalPooling pooling : {GlobalPooling::kMean, GlobalPooling::kGem, GlobalPooling::kMax}) {
    std::vector<float> descriptors;
    for (size_t i = 0; i < names.size(); ++i) {
      const auto g = GlobalDescriptor(maps[i], dims[i][0], dims[i][1], dims[i][2], pooling);
      descriptors.insert(descriptors.end(), g.begin(), g.end());
    }
    const int n = static_cast<int>(names.size()), dim = dims[0][0];
    const LabelRetrievalScores s = ScoreByLabels(NearestNeighbours(descriptors, n, dim, n - 1), labels);
    std::cout << "| " << GlobalPoolingName(pooling) << " | " << s.mean_average_precision << " | " << s.precision_at_5
              << " |";
    for (int k : ks) {
      std::set<std::pair<int, int>> pairs;
      for (const auto& [a, b] : RetrievalPairs(names, NearestNeighbours(descriptors, n, dim, k), 0)) {
        const int i = static_cast<int>(std::lower_bound(names.begin(), names.end(), a) - names.begin());
        const int j = static_cast<int>(std::lower_bound(names.begin(), names.end(), b) - names.begin());
        pairs.insert({std::min(i, j), std::max(i, j)});
      }
      if (database_path.empty()) {
        std::cout << " - (" << pairs.size() << ") |";
      } else {
        std::cout << " " << PairRecall(verified, pairs) << " (" << pairs.size() << ") |";
      }
    }
    std::cout << "\n";
  }
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunRetrievalEval); }
