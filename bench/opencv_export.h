// An "external tool": computes classical features and matches with OpenCV for a folder of images and writes them in
// one of the import formats (colmap_text, hloc_h5). Used by the import tests and the example.
#pragma once

#include <string>

#include "bench/classical_features.h"
#include "colmap_db/pairs.h"
#include "importer/importer.h"

namespace superncn {

struct OpenCVExportOptions {
  // Image folder.
  std::string image_path;
  // Output folder: colmap_text writes keypoints/ and matches.txt, hloc_h5 writes features.h5 and matches.h5.
  std::string output_dir;
  // "colmap_text" or "hloc_h5".
  ImportFormat format = ImportFormat::kColmapText;
  // "exhaustive" or "sequential".
  ImagePairing pairing = ImagePairing::kExhaustive;
  // Neighbours per image for sequential pairing.
  int sequential_overlap = 5;
  // Long side the images are resized to before detection (0 = full size); keypoints are mapped back.
  int max_image_size = 0;
  // Detector and matcher.
  ClassicalOptions features;

  void Check() const;
};

struct OpenCVExportSummary {
  int num_images = 0;
  int num_pairs = 0;
  size_t num_matches = 0;
};

OpenCVExportSummary RunOpenCVExport(const OpenCVExportOptions& options);

}  // namespace superncn
