// The pipeline behind `superncn_colmap_match`, in stages (hloc's shape):
//   extract: images -> SuperNCN keypoints and what NC needs, one entry per image in the features file;
//   match:   pairs -> matches, one entry per pair in the matches file (features read per pair, a small cache);
//   refine:  (with --refine_keypoints) tracks from all the matches, every tracked keypoint moved to where the dense
//            features agree with its track's reference (refinement/), into the refined features file;
//   import:  the one database writer (importer/importer.h, as `superncn_import --format hloc_h5`): cameras, images,
//            keypoints and matches in committed batches, COLMAP's verification of exactly these pairs, the mapper.
// Each stage can run alone over the files of the earlier ones. Everything that can be checked (images, pairs,
// weights, the database, the files' stamps) is checked before the first write of any stage. Resumable: images and
// pairs already in the files are skipped, and the import skips what the database already holds. Sharded (--shard
// K/N), extract, match and refine run as N independent processes (examples/slurm/), each into its own file.
#pragma once

#include <optional>
#include <string>

#include "colmap_db/image_reader.h"
#include "importer/importer.h"
#include "matcher/global_descriptor.h"
#include "matcher/superncn_matcher.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

// Which stages one run does: all of them, or one.
enum class PipelineStage { kAll, kExtract, kMatch, kRefine, kImport };
// Its names: "all", "extract", "match", "refine", "import". Parse throws std::invalid_argument listing them.
const ChoiceTable<PipelineStage>& PipelineStageChoices();
PipelineStage ParsePipelineStage(const std::string& name);
std::string PipelineStageName(PipelineStage stage);

// The most workers MatchPipelineOptions::workers accepts.
inline constexpr int kMaxWorkers = 256;

struct MatchPipelineOptions {
  // All stages, or one.
  PipelineStage stage = PipelineStage::kAll;
  // The database, images, cameras, verification, mapping and batches: the importer's options. Its format and
  // features / matches paths are the pipeline's own (set from the fields below).
  ImportOptions import;
  // Features file ("": beside the database, <database stem>.features.h5).
  std::string features_path;
  // Matches file ("": <database stem>.matches.h5).
  std::string matches_path;
  // Refined features file, what the import reads with refinement on ("": <database stem>.refined.h5).
  std::string refined_features_path;
  // Featuremetric keypoint refinement between matching and verification.
  KeypointAdjustmentOptions refinement;
  // Masks as COLMAP's ImageReader reads them: <mask_path>/<image name>.png, no keypoints where the mask is 0 (the
  // network still sees the whole image); an image without a mask file is not masked. "": none.
  std::string mask_path;
  // The network sees each photo upright as its EXIF orientation tag says; the keypoints stay in the stored pixel
  // grid, which is what COLMAP reads (it ignores the tag). false: the stored pixels as they are.
  bool apply_exif_orientation = true;
  // Optional `name1 name2` pairs file; else `pairs`, else `pairing`.
  std::string pairs_path;
  // Pairs given in memory (the Python module's list; no flag), instead of a pairs file; else `pairing`.
  std::optional<ImagePairNames> pairs;
  // Pairs when there is no pairs file.
  ImagePairing pairing = ImagePairing::kExhaustive;
  // Neighbours per image for sequential pairing.
  int sequential_overlap = 10;
  // Retrieval pairing: each image with its num_neighbours most similar images by a global descriptor pooled from
  // the encoder's 1/16 descriptors (matcher/global_descriptor.h), symmetric.
  int num_neighbours = 10;
  // Pooling of the retrieval's global descriptor.
  GlobalPooling retrieval_pooling = GlobalPooling::kGem;
  // Retrieval pairing: also each image with its next this many images (0: retrieval alone).
  int retrieval_sequential_overlap = 0;
  // SuperNCN checkpoint: a file or a shipped model's name (ResolveWeightsPath); "" = the installed default model.
  std::string weights;
  // Run with random weights when none are given (tests only).
  bool allow_untrained = false;
  // The network and merge.
  SuperNCNMatcherOptions matcher;
  // Images whose features the match stage keeps in memory (least recently used go), per worker.
  int feature_cache_size = 8;
  // Images (extract stage) and pairs (match stage) in flight at once, each worker with its own copy of the network
  // on matcher.num_threads / workers libtorch threads (at least 1); the files get what one worker would write.
  int workers = 1;
  // "K/N": the extract, match or refine stage takes every N-th image (pair, for match) from the K-th on, into its
  // own shard file (formats/shards.h); the later stages read every shard file. "": all.
  std::string shard;

  // Throws std::invalid_argument naming the field.
  void Check() const;
  std::string FeaturesPath() const;
  std::string MatchesPath() const;
  std::string RefinedFeaturesPath() const;
};

struct MatchPipelineSummary {
  int num_images = 0, images_extracted = 0, images_in_file = 0;
  int num_pairs = 0, pairs_matched = 0, pairs_in_file = 0;
  int images_refined = 0, num_tracks = 0;  // refinement: images written, tracks refined
  int refinement_maps = 0;                 // refinement: the images' dense maps computed (encoder passes)
  int refinement_patches = 0;              // refinement: the images whose stored windows it read instead
  double mean_refinement_shift = 0;        // network pixels, over the moved observations
  size_t num_matches = 0;
  int workers = 1;  // of the extract and match stages: their seconds below are summed over the workers
  double seconds_decode = 0, seconds_encoder = 0, seconds_read = 0, seconds_nc = 0, seconds_merge = 0, seconds_sift = 0,
         seconds_refine = 0, seconds_refine_maps = 0, seconds_refine_patches = 0,
         seconds_write = 0;  // refine_maps and refine_patches: within refine
  std::string model;         // the weights' file name and hash (SuperNCNMatcher::ModelFingerprint)
  std::string features_path, matches_path;
  std::string refined_features_path;    // with refinement: the features file the import reads (hloc's layout)
  std::optional<ImportSummary> import;  // when the import stage ran
  std::string ToString() const;
};

MatchPipelineSummary RunMatchPipeline(const MatchPipelineOptions& options);

}  // namespace superncn
