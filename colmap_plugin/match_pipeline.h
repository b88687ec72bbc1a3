// The pipeline behind `superncn_colmap_match`: images -> SuperNCN keypoints (once per image) -> matches per pair ->
// COLMAP database in committed batches -> COLMAP verification of exactly these pairs -> optionally `colmap mapper`.
//
// Everything that can be checked (images, pairs, weights, the database and its lock, keypoints already stored) is
// checked before the first write. Resumable: images whose identical keypoints are stored and pairs that have matches
// are skipped, so a rerun after an interruption finishes the rest.
#pragma once

#include <optional>
#include <string>

#include "colmap_plugin/colmap_runner.h"
#include "colmap_plugin/image_reader.h"
#include "matcher/superncn_matcher.h"

namespace superncn {

struct MatchPipelineOptions {
  // COLMAP database (created with the 3.8 layout when missing).
  std::string database_path;
  // Image folder.
  std::string image_path;
  // Optional list of image names (default: every image under image_path).
  std::string image_list_path;
  // Optional `name1 name2` pairs file; else `pairing`.
  std::string pairs_path;
  // "exhaustive" or "sequential" (when no pairs file).
  std::string pairing = "exhaustive";
  // Neighbours per image for sequential pairing.
  int sequential_overlap = 10;
  // SuperNCN checkpoint ("" = the installed default model).
  std::string weights;
  // Run with random weights when none are given (tests only).
  bool allow_untrained = false;
  // The network and merge.
  SuperNCNMatcherOptions matcher;
  // Camera setup of new images (COLMAP's ImageReader conventions).
  ImageReaderOptions camera;
  // Do not run COLMAP's verification.
  bool skip_verification = false;
  // Run the mapper after verification.
  bool reconstruct = false;
  // Mapper output folder.
  std::string output_path;
  // Replace keypoints / matches already in the database.
  bool overwrite = false;
  // Images per committed transaction.
  int image_batch_size = 20;
  // Pairs per committed transaction.
  int pair_batch_size = 50;
  // COLMAP's verification; its num_threads must stay at the default (Check() refuses another value): colmap_threads
  // sets it.
  VerificationOptions verification;
  // Threads of COLMAP's verification and mapper. 1 makes both reproducible: COLMAP 3.8's RANSAC draws from a
  // generator shared by its worker threads in whatever order they run, and Ceres sums in thread order, so with more
  // threads the same matches verify and map differently from run to run (Sacre-Coeur: 10 or 3 images registered).
  // -1: all cores.
  int colmap_threads = 1;
  // colmap binary ("" = from PATH).
  std::string colmap_path;

  bool Check() const;
};

struct MatchPipelineSummary {
  int num_images = 0, images_added = 0, images_extracted = 0;
  int num_pairs = 0, pairs_matched = 0, pairs_skipped = 0, pairs_verified = 0;
  size_t num_matches = 0;
  double seconds_decode = 0, seconds_encoder = 0, seconds_nc = 0, seconds_merge = 0, seconds_write = 0,
         seconds_verify = 0, seconds_map = 0;
  std::string model;
  std::optional<ReconstructionSummary> reconstruction;
  std::string ToString() const;
};

MatchPipelineSummary RunMatchPipeline(const MatchPipelineOptions& options);

}  // namespace superncn
