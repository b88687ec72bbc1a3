// The import pipeline behind `superncn_import`: read external features and matches, validate everything, then write
// them into a COLMAP database in committed batches and run COLMAP's geometric verification.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "colmap_db/colmap_runner.h"
#include "colmap_db/image_reader.h"
#include "colmap_db/pairs.h"
#include "util/choices.h"

namespace superncn {

// The formats of the features and matches the importer reads: COLMAP's text keypoint files and match list, or hloc's
// HDF5 files (what superncn_colmap_match writes).
enum class ImportFormat { kColmapText, kHlocH5 };
// Its names: "colmap_text", "hloc_h5". Parse throws std::invalid_argument listing them.
const ChoiceTable<ImportFormat>& ImportFormatChoices();
ImportFormat ParseImportFormat(const std::string& name);

struct ImportOptions {
  // COLMAP database (created with the 3.8 layout when it does not exist).
  std::string database_path;
  // Root folder of the images (names are relative to it).
  std::string image_path;
  // Optional list of image names to import (default: every image that has features).
  std::string image_list_path;
  // Only these images (as image_list_path; both given: images in both). Every one must have features.
  std::vector<std::string> image_names;
  // Only these pairs (default: every pair of the matches file between imported images). Every one must have matches.
  std::optional<ImagePairNames> pairs;
  // Store the descriptors the features carry (hloc_h5: uint8 ones always, float ones where the schema allows).
  bool import_descriptors = true;
  // The features' and matches' format.
  ImportFormat format = ImportFormat::kColmapText;
  // colmap_text: folder with `<image name>.txt` keypoint files.
  std::string keypoints_dir;
  // hloc_h5: features.h5.
  std::string features_path;
  // hloc_h5: also read every shard file beside features_path and matches_path (<stem>.shard-K-of-N.h5,
  // formats/shards.h); an image in two files must have the same keypoints in both.
  bool with_shards = false;
  // colmap_text: match list; hloc_h5: matches.h5.
  std::string matches_path;
  // Write matches only; do not run COLMAP's verification.
  bool skip_verification = false;
  // Replace keypoints and matches that already exist (and their verification) instead of refusing / skipping.
  bool overwrite = false;
  // Images per committed transaction (a kill loses at most one batch).
  int image_batch_size = 20;
  // Pairs per committed transaction.
  int pair_batch_size = 50;
  // Run `colmap mapper` after verification and print the reconstruction summary.
  bool reconstruct = false;
  // Localisation: register the new images into this existing model (a folder with cameras, images and points3D)
  // after verification, with `colmap image_registrator` and `colmap bundle_adjuster`, into output_path; the input
  // model is not modified. "": off.
  std::string register_into;
  // Mapper output folder (required with reconstruct and register_into).
  std::string output_path;
  // Camera setup of new images.
  ImageReaderOptions camera;
  // COLMAP's verification; its num_threads must stay at the default (Check() refuses another value): colmap_threads
  // sets it.
  VerificationOptions verification;
  // Threads of COLMAP's verification and mapper. 1 makes both reproducible: COLMAP 3.8's RANSAC draws from a
  // generator shared by its worker threads in whatever order they run, and Ceres sums in thread order, so with more
  // threads the same matches verify and map differently from run to run (Sacre-Coeur: 10 or 3 images registered).
  // -1: all cores.
  int colmap_threads = 1;
  // The colmap binary ("" = from PATH).
  std::string colmap_path;

  // Throws std::invalid_argument naming the field.
  void Check() const;
};

struct ImportSummary {
  int images_added = 0;         // new image rows
  int keypoints_written = 0;    // images whose keypoints were written
  int keypoints_unchanged = 0;  // images whose identical keypoints were already in the database
  int pairs_written = 0;
  int pairs_skipped = 0;  // pairs that already had matches (kept as they were)
  size_t matches_written = 0;
  int pairs_verified = 0;  // pairs with a geometry after verification (of the imported ones)
  double read_seconds = 0, write_seconds = 0, verify_seconds = 0, map_seconds = 0;
  std::optional<ReconstructionSummary> reconstruction;  // with --reconstruct or --register_into
  std::string ToString() const;
};

// The images image_list_path and image_names ask for (both given: the images in both); empty when neither is given.
std::vector<std::string> ListedImages(const ImportOptions& options);

// Runs the import. Throws InputFileError / DatabaseError / std::invalid_argument for bad input before anything is
// written, std::runtime_error when COLMAP fails.
ImportSummary RunImport(const ImportOptions& options);

// What the import of these images would refuse about the database, for stages that write files before it: the
// database opens as COLMAP's (or is absent), no other writer holds it, and the images agree with its cameras and
// with options.camera (single-camera sizes, models, parameters). Writes nothing; throws as RunImport would.
void CheckDatabaseBeforeImport(const ImportOptions& options, const std::vector<ImageFileInfo>& files);

}  // namespace superncn
