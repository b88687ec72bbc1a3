#include "bench/opencv_export.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "colmap_db/image_integrity.h"
#include "formats/colmap_text_format.h"
#include "formats/hloc_h5_format.h"
#include "util/image_files.h"

namespace superncn {
namespace fs = std::filesystem;

void OpenCVExportOptions::Check() const {
  if (image_path.empty()) throw std::invalid_argument("OpenCVExportOptions::image_path is empty");
  if (output_dir.empty()) throw std::invalid_argument("OpenCVExportOptions::output_dir is empty");
  if (pairing == ImagePairing::kRetrieval) throw std::invalid_argument("pairing must be exhaustive or sequential");
  if (max_image_size < 0) throw std::invalid_argument("max_image_size must be >= 0");
  return features.Check();
}

OpenCVExportSummary RunOpenCVExport(const OpenCVExportOptions& o) {
  o.Check();
  const std::vector<std::string> names = ListImageNames(o.image_path);
  std::vector<ClassicalFeatures> features;
  std::vector<ImageFeatures> exported;
  std::vector<std::pair<int, int>> sizes;
  for (const auto& name : names) {
    const std::string path = (fs::path(o.image_path) / name).string();
    cv::Mat gray = DecodeImage(path, ImageColour::kGray);
    sizes.emplace_back(gray.cols, gray.rows);
    double scale = 1.0;
    if (o.max_image_size > 0 && std::max(gray.cols, gray.rows) > o.max_image_size) {
      scale = static_cast<double>(o.max_image_size) / std::max(gray.cols, gray.rows);
      cv::resize(gray, gray, cv::Size(), scale, scale, cv::INTER_AREA);
    }
    ClassicalFeatures f = DetectClassical(gray, o.features);
    // Back to full resolution (pixel-centre convention: (x + 0.5) / scale - 0.5).
    for (auto& k : f.keypoints) {
      k.pt.x = static_cast<float>((k.pt.x + 0.5) / scale - 0.5);
      k.pt.y = static_cast<float>((k.pt.y + 0.5) / scale - 0.5);
      k.size = static_cast<float>(k.size / scale);
    }
    ImageFeatures e;
    e.keypoints = ToColmapKeypoints(f);
    e.descriptors = ToColmapDescriptors(f);
    exported.push_back(std::move(e));
    features.push_back(std::move(f));
  }
  const ImagePairNames pairs =
      o.pairing == ImagePairing::kExhaustive ? ExhaustivePairs(names) : SequentialPairs(names, o.sequential_overlap);
  std::vector<PairMatches> matches;
  std::vector<int> counts1;
  OpenCVExportSummary summary;
  summary.num_images = static_cast<int>(names.size());
  for (const auto& [a, b] : pairs) {
    const size_t ia = std::find(names.begin(), names.end(), a) - names.begin();
    const size_t ib = std::find(names.begin(), names.end(), b) - names.begin();
    PairMatches p;
    p.name1 = a;
    p.name2 = b;
    p.matches = MatchClassical(features[ia], features[ib], o.features);
    summary.num_matches += p.matches.size();
    counts1.push_back(static_cast<int>(features[ia].keypoints.size()));
    matches.push_back(std::move(p));
  }
  summary.num_pairs = static_cast<int>(matches.size());
  fs::create_directories(o.output_dir);
  if (o.format == ImportFormat::kColmapText) {
    for (size_t i = 0; i < names.size(); ++i) {
      WriteColmapTextFeatures((fs::path(o.output_dir) / "keypoints" / (names[i] + ".txt")).string(), exported[i]);
    }
    WriteColmapTextMatches((fs::path(o.output_dir) / "matches.txt").string(), matches);
  } else {
    WriteHlocFeatures((fs::path(o.output_dir) / "features.h5").string(), names, exported, sizes, true);
    WriteHlocMatches((fs::path(o.output_dir) / "matches.h5").string(), matches, counts1);
  }
  return summary;
}

}  // namespace superncn
