#include "matcher/superncn_matcher.h"

#include <dlfcn.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

#include "matcher/keypoint_adaptation.h"
#include "matcher/keypoint_map.h"
#include "matcher/merge.h"
#include "matcher/sift_features.h"
#include "matcher/sparse_consensus.h"
#include "matcher/superncn_model.h"
#include "util/image_files.h"
#include "util/timer.h"

#ifndef SUPERNCN_MODEL_DIR
#define SUPERNCN_MODEL_DIR ""
#endif
#ifndef SUPERNCN_SOURCE_MODEL_DIR
#define SUPERNCN_SOURCE_MODEL_DIR ""
#endif

namespace superncn {
namespace {

// The merge's options from the matcher's (the plain cell-centre variant has no neighbours to search).
MergeOptions MergeOptionsOf(const SuperNCNMatcherOptions& o) {
  MergeOptions merge;
  merge.neighbour_radius = o.keypoint_mode == KeypointMode::kCellCentres ? 0 : o.neighbour_radius;
  merge.max_ratio = o.merge_max_ratio;
  return merge;
}

}  // namespace

const ChoiceTable<ConsensusMode>& ConsensusModeChoices() {
  static const ChoiceTable<ConsensusMode> kChoices = {{"sparse", ConsensusMode::kSparse},
                                                      {"dense", ConsensusMode::kDense}};
  return kChoices;
}
ConsensusMode ParseConsensusMode(const std::string& name) {
  return ParseChoice(ConsensusModeChoices(), "consensus mode", name);
}
std::string ConsensusModeName(ConsensusMode mode) { return ChoiceName(ConsensusModeChoices(), "consensus mode", mode); }

const ChoiceTable<KeypointMode>& KeypointModeChoices() {
  static const ChoiceTable<KeypointMode> kChoices = {{"keypoints", KeypointMode::kKeypoints},
                                                     {"cell_centres", KeypointMode::kCellCentres}};
  return kChoices;
}
KeypointMode ParseKeypointMode(const std::string& name) {
  return ParseChoice(KeypointModeChoices(), "keypoint mode", name);
}
std::string KeypointModeName(KeypointMode mode) { return ChoiceName(KeypointModeChoices(), "keypoint mode", mode); }

const ChoiceTable<SiftCombination>& SiftCombinationChoices() {
  static const ChoiceTable<SiftCombination> kChoices = {{"union", SiftCombination::kUnion},
                                                        {"better_model", SiftCombination::kBetterModel}};
  return kChoices;
}
SiftCombination ParseSiftCombination(const std::string& name) {
  return ParseChoice(SiftCombinationChoices(), "SIFT combination", name);
}
std::string SiftCombinationName(SiftCombination combination) {
  return ChoiceName(SiftCombinationChoices(), "SIFT combination", combination);
}

const ChoiceTable<DescriptorPrecision>& DescriptorPrecisionChoices() {
  static const ChoiceTable<DescriptorPrecision> kChoices = {{"float32", DescriptorPrecision::kFloat32},
                                                            {"float16", DescriptorPrecision::kFloat16}};
  return kChoices;
}
DescriptorPrecision ParseDescriptorPrecision(const std::string& name) {
  return ParseChoice(DescriptorPrecisionChoices(), "descriptor precision", name);
}
std::string DescriptorPrecisionName(DescriptorPrecision precision) {
  return ChoiceName(DescriptorPrecisionChoices(), "descriptor precision", precision);
}

const ChoiceTable<MergeDescriptor>& MergeDescriptorChoices() {
  static const ChoiceTable<MergeDescriptor> kChoices = {{"fine", MergeDescriptor::kFine},
                                                        {"coarse", MergeDescriptor::kCoarse}};
  return kChoices;
}
MergeDescriptor ParseMergeDescriptor(const std::string& name) {
  return ParseChoice(MergeDescriptorChoices(), "merge descriptor", name);
}
std::string MergeDescriptorName(MergeDescriptor descriptor) {
  return ChoiceName(MergeDescriptorChoices(), "merge descriptor", descriptor);
}

struct ExtractedFeatures::Internal {
  torch::Tensor descriptors_16;           // [1, 256, h16, w16] on the matcher's device
  CellKeypoints keypoints;                // network grid, with merge descriptors
  std::vector<uint8_t> sift_descriptors;  // [M, 128] of the keypoints after the network's
};

struct SuperNCNMatcher::Impl {
  SuperNCNModel model{nullptr};
  ModelProvenance provenance;
  std::string fingerprint;
  bool trained = false;
  torch::Device device{torch::kCPU};
};

void SuperNCNMatcherOptions::Check() const {
  if (max_image_size < 64) throw std::invalid_argument("SuperNCNMatcherOptions::max_image_size must be >= 64");
  if (keypoint_threshold < 0 || keypoint_threshold >= 1) {
    throw std::invalid_argument("SuperNCNMatcherOptions::keypoint_threshold must be in [0, 1)");
  }
  if (!(min_keypoint_contrast >= 0 && min_keypoint_contrast <= 255)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::min_keypoint_contrast must be in [0, 255]");
  }
  if (keypoint_nms_radius < 0 || keypoint_nms_radius > kMaxKeypointNmsRadius) {
    throw std::invalid_argument("SuperNCNMatcherOptions::keypoint_nms_radius must be in [0, " +
                                std::to_string(kMaxKeypointNmsRadius) + "]");
  }
  if (keypoint_adaptation_warps < 0 || keypoint_adaptation_warps > kMaxKeypointAdaptationWarps) {
    throw std::invalid_argument("SuperNCNMatcherOptions::keypoint_adaptation_warps must be in [0, " +
                                std::to_string(kMaxKeypointAdaptationWarps) + "]");
  }
  if (!(keypoint_adaptation_scale > 0 && keypoint_adaptation_scale <= 1)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::keypoint_adaptation_scale must be in (0, 1]");
  }
  if (!(keypoint_map_blur >= 0 && keypoint_map_blur <= 8)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::keypoint_map_blur must be in [0, 8]");
  }
  if (consensus != ConsensusMode::kSparse && consensus != ConsensusMode::kDense) {
    throw std::invalid_argument("SuperNCNMatcherOptions::consensus must be sparse or dense");
  }
  if (consensus_neighbours < 1)
    throw std::invalid_argument("SuperNCNMatcherOptions::consensus_neighbours must be >= 1");
  if (min_cell_score < 0 || min_cell_score > 1)
    throw std::invalid_argument("SuperNCNMatcherOptions::min_cell_score must be in [0, 1]");
  MergeOptions merge;  // checked with the radius as given, which the cell-centre variant then ignores
  merge.neighbour_radius = neighbour_radius;
  merge.max_ratio = merge_max_ratio;
  merge.Check();
  local_consistency.Check();
  if (!(guided_min_similarity >= -1))
    throw std::invalid_argument("SuperNCNMatcherOptions::guided_min_similarity must be >= -1 (> 1: off)");
  if (num_threads != kAllCores && (num_threads < 1 || num_threads > kMaxThreads)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::num_threads must be -1 (all cores) or in [1, " +
                                std::to_string(kMaxThreads) + "]");
  }
  if (sift_max_features < 0 || sift_max_features > kMaxSiftFeatures) {
    throw std::invalid_argument("SuperNCNMatcherOptions::sift_max_features must be in [0, " +
                                std::to_string(kMaxSiftFeatures) + "]");
  }
  if (!(sift_max_ratio > 0 && sift_max_ratio <= 1)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::sift_max_ratio must be in (0, 1]");
  }
  if (descriptor_precision != DescriptorPrecision::kFloat32 && descriptor_precision != DescriptorPrecision::kFloat16) {
    throw std::invalid_argument("SuperNCNMatcherOptions::descriptor_precision must be float32 or float16");
  }
  if (sift_combination != SiftCombination::kUnion && sift_combination != SiftCombination::kBetterModel) {
    throw std::invalid_argument("SuperNCNMatcherOptions::sift_combination must be union or better_model");
  }
  if (!(sift_combination_max_error > 0 && sift_combination_max_error <= 100)) {
    throw std::invalid_argument("SuperNCNMatcherOptions::sift_combination_max_error must be in (0, 100] px");
  }
  if (device != "cpu" && device != "cuda")
    throw std::invalid_argument("SuperNCNMatcherOptions::device must be cpu or cuda");
}

std::string SuperNCNMatcherOptions::ExtractionStamp() const {
  std::ostringstream ss;
  ss << "max_image_size=" << max_image_size << "\nkeypoint_threshold=" << keypoint_threshold
     << "\nmin_keypoint_contrast=" << min_keypoint_contrast
     << "\nkeypoint_refinement=" << SubpixelMethodName(keypoint_subpixel)  // the stamps' old key: files stay valid
     << "\nkeypoint_nms_radius=" << keypoint_nms_radius
     << "\nkeypoint_detector=" << KeypointDetectorName(keypoint_detector)
     << "\nkeypoint_adaptation_warps=" << keypoint_adaptation_warps
     << "\nkeypoint_mode=" << KeypointModeName(keypoint_mode)
     << "\nmerge_descriptor=" << MergeDescriptorName(merge_descriptor) << "\n";
  if (keypoint_adaptation_scale != 1.0 && keypoint_adaptation_warps > 0) {  // full-size warps' files stay valid
    ss << "keypoint_adaptation_scale=" << keypoint_adaptation_scale << "\n";
  }
  if (keypoint_map_blur > 0) ss << "keypoint_map_blur=" << keypoint_map_blur << "\n";  // older files stay valid
  if (sift_max_features > 0) ss << "sift_max_features=" << sift_max_features << "\n";  // older files stay valid
  if (descriptor_precision != DescriptorPrecision::kFloat32) {  // float32's (older) files stay valid
    ss << "descriptor_precision=" << DescriptorPrecisionName(descriptor_precision) << "\n";
  }
  return ss.str();
}

std::string SuperNCNMatcherOptions::MatchingStamp() const {
  std::ostringstream ss;
  ss << ExtractionStamp() << "consensus=" << ConsensusModeName(consensus)
     << "\nconsensus_neighbours=" << consensus_neighbours << "\nmin_cell_score=" << min_cell_score
     << "\nneighbour_radius=" << neighbour_radius << "\nmerge_max_ratio=" << merge_max_ratio
     << "\nlocal_consistency.max_residual=" << local_consistency.max_residual
     << "\nlocal_consistency.num_neighbours=" << local_consistency.num_neighbours
     << "\nlocal_consistency.radius=" << local_consistency.radius
     << "\nlocal_consistency.min_support=" << local_consistency.min_support
     << "\nlocal_consistency.num_hypotheses=" << local_consistency.num_hypotheses
     << "\nlocal_consistency.seed=" << local_consistency.seed << "\nguided_min_similarity=" << guided_min_similarity
     << "\n";
  if (sift_max_features > 0) ss << "sift_max_ratio=" << sift_max_ratio << "\n";
  if (sift_max_features > 0 && sift_combination != SiftCombination::kUnion) {  // union's files stay valid
    ss << "sift_combination=" << SiftCombinationName(sift_combination)
       << "\nsift_combination_max_error=" << sift_combination_max_error << "\n";
  }
  return ss.str();
}

void FeatureArrays::CheckKeypoints(const std::string& where) const {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(where + ": " + what); };
  const size_t n_all = scores.size(), n = cell.size();
  if (keypoints.size() != 2 * n_all || network_xy.size() != 2 * n || n > n_all) {
    fail("keypoints, scores, network positions and cells disagree on the number of keypoints");
  }
  for (size_t i = 0; i < n_all; ++i) {  // COLMAP's convention: the image covers [0, w] x [0, h]
    const float x = keypoints[2 * i], y = keypoints[2 * i + 1];
    if (!(x >= 0 && y >= 0 && x <= transform.original_width && y <= transform.original_height)) {
      fail("keypoint " + std::to_string(i) + " (" + std::to_string(x) + ", " + std::to_string(y) +
           ") is not inside the " + std::to_string(transform.original_width) + "x" +
           std::to_string(transform.original_height) + " image");
    }
  }
  for (size_t i = 0; i < n; ++i) {  // network pixel centres at integers: the grid covers [-0.5, W - 0.5]
    const float x = network_xy[2 * i], y = network_xy[2 * i + 1];
    if (!(x >= -0.5f && y >= -0.5f && x <= transform.net_width - 0.5f && y <= transform.net_height - 0.5f)) {
      fail("network position " + std::to_string(i) + " (" + std::to_string(x) + ", " + std::to_string(y) +
           ") is not inside the " + std::to_string(transform.net_width) + "x" + std::to_string(transform.net_height) +
           " network grid");
    }
  }
  if (transform.net_width % 16 != 0 || transform.net_height % 16 != 0 || transform.net_width <= 0 ||
      transform.net_height <= 0 || transform.original_width <= 0 || transform.original_height <= 0) {
    fail("invalid image / network size");
  }
}

void FeatureArrays::Check(const std::string& where) const {
  auto fail = [&](const std::string& what) { throw std::invalid_argument(where + ": " + what); };
  CheckKeypoints(where);
  const size_t n_all = scores.size(), n = cell.size();
  if (sift_descriptors.size() != (n_all - n) * kSiftDimension) {
    fail("the " + std::to_string(n_all - n) + " keypoints after the network's " + std::to_string(n) + " have " +
         std::to_string(sift_descriptors.size() / kSiftDimension) + " SIFT descriptors");
  }
  if (cells_h != transform.net_height / 16 || cells_w != transform.net_width / 16) {
    fail("descriptor grid " + std::to_string(cells_h) + "x" + std::to_string(cells_w) +
         " does not match network size " + std::to_string(transform.net_width) + "x" +
         std::to_string(transform.net_height));
  }
  if (descriptor_channels <= 0 ||
      descriptors_16.size() != static_cast<size_t>(descriptor_channels) * cells_h * cells_w) {
    fail("descriptor map size disagrees with [C, cells_h, cells_w]");
  }
  if (merge_dim <= 0 || merge_descriptors.size() != n * merge_dim) fail("merge descriptors disagree with [N, dim]");
  for (const int32_t c : cell) {
    if (c < 0 || c >= cells_h * cells_w) fail("keypoint cell index out of range");
  }
}

FeatureArrays KeepKeypointsInMask(FeatureArrays a, const cv::Mat& mask, const std::string& where) {
  if (mask.type() != CV_8UC1) throw std::invalid_argument(where + ": a mask must be 8-bit single-channel");
  if (mask.cols != a.transform.original_width || mask.rows != a.transform.original_height) {
    throw std::invalid_argument(where + ": mask is " + std::to_string(mask.cols) + "x" + std::to_string(mask.rows) +
                                ", its image " + std::to_string(a.transform.original_width) + "x" +
                                std::to_string(a.transform.original_height));
  }
  // The network's keypoints first, then SIFT's: each part keeps its own order and its own descriptors.
  size_t kept = 0, kept_network = 0;
  const size_t n_all = a.scores.size(), n = a.cell.size(), dim = static_cast<size_t>(a.merge_dim);
  for (size_t i = 0; i < n_all; ++i) {
    // COLMAP's convention: pixel (col, row) covers [col, col + 1) x [row, row + 1).
    const int col = std::clamp(static_cast<int>(std::floor(a.keypoints[2 * i])), 0, mask.cols - 1);
    const int row = std::clamp(static_cast<int>(std::floor(a.keypoints[2 * i + 1])), 0, mask.rows - 1);
    if (mask.at<uint8_t>(row, col) == 0) continue;
    for (int c = 0; c < 2; ++c) a.keypoints[2 * kept + c] = a.keypoints[2 * i + c];
    a.scores[kept] = a.scores[i];
    if (i < n) {
      for (int c = 0; c < 2; ++c) a.network_xy[2 * kept + c] = a.network_xy[2 * i + c];
      a.cell[kept] = a.cell[i];
      std::copy_n(a.merge_descriptors.begin() + i * dim, dim, a.merge_descriptors.begin() + kept * dim);
      ++kept_network;
    } else {
      std::copy_n(a.sift_descriptors.begin() + (i - n) * kSiftDimension, kSiftDimension,
                  a.sift_descriptors.begin() + (kept - kept_network) * kSiftDimension);
    }
    ++kept;
  }
  a.keypoints.resize(2 * kept);
  a.network_xy.resize(2 * kept_network);
  a.scores.resize(kept);
  a.cell.resize(kept_network);
  a.merge_descriptors.resize(kept_network * dim);
  a.sift_descriptors.resize((kept - kept_network) * kSiftDimension);
  return a;
}

FeatureArrays SuperNCNMatcher::ToArrays(const ExtractedFeatures& f) {
  if (!f.internal) throw std::invalid_argument("ToArrays needs features from Extract()");
  FeatureArrays a;
  a.transform = f.transform;
  a.keypoints = f.keypoints;
  a.scores = f.scores;
  const CellKeypoints& k = f.internal->keypoints;
  a.network_xy = k.xy;
  a.cell.assign(k.cell.begin(), k.cell.end());
  a.merge_descriptors = k.descriptors;
  a.merge_dim = k.dim;
  a.sift_descriptors = f.internal->sift_descriptors;
  const torch::Tensor d = f.internal->descriptors_16.contiguous().cpu();  // [1, C, h16, w16]
  a.descriptor_channels = static_cast<int>(d.size(1));
  a.cells_h = static_cast<int>(d.size(2));
  a.cells_w = static_cast<int>(d.size(3));
  a.descriptors_16.assign(d.data_ptr<float>(), d.data_ptr<float>() + d.numel());
  return a;
}

ExtractedFeatures SuperNCNMatcher::FromArrays(FeatureArrays a) const {
  a.Check("FromArrays");
  // Arrays from a file of this model's stamp have its shapes; anything else is damage, named here rather than as a
  // tensor shape deep in NC.
  if (a.descriptor_channels != kDescriptorChannels) {
    throw std::invalid_argument("the descriptor map has " + std::to_string(a.descriptor_channels) +
                                " channels, the model's " + std::to_string(kDescriptorChannels));
  }
  const bool fine =
      options_.merge_descriptor == MergeDescriptor::kFine && options_.keypoint_mode == KeypointMode::kKeypoints;
  const int merge_dim = fine ? kFineFeatureChannels : kDescriptorChannels;
  if (a.merge_dim != merge_dim) {
    throw std::invalid_argument("the merge descriptors have " + std::to_string(a.merge_dim) + " dimensions, the " +
                                "options' " + std::to_string(merge_dim));
  }
  ExtractedFeatures f;
  f.transform = a.transform;
  f.keypoints = std::move(a.keypoints);
  f.scores = a.scores;
  auto internal = std::make_shared<ExtractedFeatures::Internal>();
  internal->descriptors_16 =
      torch::from_blob(a.descriptors_16.data(), {1, a.descriptor_channels, a.cells_h, a.cells_w}, torch::kFloat)
          .clone()
          .to(impl_->device);
  CellKeypoints& k = internal->keypoints;
  k.cells_h = a.cells_h;
  k.cells_w = a.cells_w;
  k.score.assign(a.scores.begin(), a.scores.begin() + a.num_network_keypoints());
  k.xy = std::move(a.network_xy);
  k.cell.assign(a.cell.begin(), a.cell.end());
  k.by_cell.assign(static_cast<size_t>(k.cells_h) * k.cells_w, {});
  for (int i = 0; i < k.size(); ++i) k.by_cell[k.cell[i]].push_back(i);
  k.descriptors = std::move(a.merge_descriptors);
  k.dim = a.merge_dim;
  internal->sift_descriptors = std::move(a.sift_descriptors);
  f.internal = std::move(internal);
  return f;
}

namespace {

// Model folders of an install that was moved or installed with another --prefix than configured: beside the binary
// this code is linked into, an executable in <prefix>/bin or the Python module in <prefix>/lib/pythonX.Y/dist-packages.
std::vector<std::filesystem::path> InstallModelDirsBesideBinary() {
  std::vector<std::filesystem::path> binaries;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) binaries.push_back(exe);
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&InstallModelDirsBesideBinary), &info) && info.dli_fname && *info.dli_fname) {
    binaries.push_back(std::filesystem::absolute(info.dli_fname, ec));
  }
  std::vector<std::filesystem::path> dirs;
  for (const auto& binary : binaries) {
    for (const char* up : {"..", "../../.."}) dirs.push_back(binary.parent_path() / up / SUPERNCN_INSTALLED_MODEL_DIR);
  }
  return dirs;
}

}  // namespace

namespace {

// The shipped model file `name` in the install's or the source tree's models folder, or "".
std::string ShippedModelPath(const std::string& name) {
  std::vector<std::filesystem::path> dirs = InstallModelDirsBesideBinary();
  dirs.insert(dirs.end(), {SUPERNCN_MODEL_DIR, SUPERNCN_SOURCE_MODEL_DIR});
  for (const auto& dir : dirs) {
    if (dir.empty()) continue;
    const auto p = dir / name;
    if (std::filesystem::is_regular_file(p)) return std::filesystem::weakly_canonical(p).string();
  }
  return "";
}

}  // namespace

std::string DefaultWeightsPath() {
  const char* env = std::getenv("SUPERNCN_WEIGHTS");
  if (env && *env) return env;
  return ShippedModelPath(kDefaultModelFile);
}

std::string ResolveWeightsPath(const std::string& weights) {
  const std::filesystem::path path(weights);
  if (weights.empty() || std::filesystem::exists(path) || path.has_parent_path()) return weights;
  const std::string shipped = ShippedModelPath(weights);
  return shipped.empty() ? weights : shipped;
}

SuperNCNMatcher::SuperNCNMatcher(const SuperNCNMatcherOptions& options, const std::string& weights_path,
                                 bool allow_untrained)
    : options_(options), impl_(std::make_unique<Impl>()) {
  options.Check();
  at::set_num_threads(ResolveThreads(options.num_threads));  // Debian's libtorch starts with 1 thread
  if (options.device == "cuda") {
    if (!torch::cuda::is_available())
      throw std::invalid_argument("device cuda requested but this libtorch has no CUDA device");
    impl_->device = torch::Device(torch::kCUDA);
  }
  if (weights_path.empty()) {
    if (!allow_untrained) {
      throw std::invalid_argument(
          "no trained weights found (pass --weights, set SUPERNCN_WEIGHTS, or install "
          "models/" +
          std::string(kDefaultModelFile) + "); an untrained model needs --allow_untrained");
    }
    torch::manual_seed(0);  // a reproducible random model
    impl_->model = SuperNCNModel(ModelArchitecture{});
    impl_->fingerprint = "untrained, seed 0";
  } else {
    const std::string path = ResolveWeightsPath(weights_path);
    LoadedModel loaded = LoadCheckpoint(path);
    if (!loaded.trained && !allow_untrained) {
      throw CheckpointError(path + ": these weights are marked untrained; pass --allow_untrained to use them");
    }
    impl_->model = loaded.model;
    impl_->provenance = loaded.provenance;
    impl_->trained = loaded.trained;
    impl_->fingerprint = std::filesystem::path(path).filename().string() + ", fnv1a64 " + FileFingerprint(path);
  }
  impl_->model->to(impl_->device);
  impl_->model->eval();
  impl_->model->features->FoldBatchNormForInference();  // the matcher never trains or saves its model
  impl_->model->features->ToChannelsLastForInference();
}

SuperNCNMatcher::~SuperNCNMatcher() = default;

std::string SuperNCNMatcher::ModelDescription() const {
  if (!impl_->trained) return "untrained (random weights, for tests only)";
  return impl_->provenance.notes.empty() ? impl_->provenance.command : impl_->provenance.notes;
}

const std::string& SuperNCNMatcher::ModelFingerprint() const { return impl_->fingerprint; }

namespace {

// The image as the network sees it: resized to t's grid (area averaging when shrinking), in [0, 1].
struct NetworkInput {
  cv::Mat resized;      // CV_32F, net_height x net_width
  torch::Tensor image;  // [1, 1, H, W] on `device`
};

NetworkInput MakeNetworkInput(const cv::Mat& gray, const ResizeTransform& t, const torch::Device& device) {
  NetworkInput in;
  cv::resize(gray, in.resized, cv::Size(t.net_width, t.net_height), 0, 0,
             t.net_width < gray.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
  in.resized.convertTo(in.resized, CV_32F, 1.0 / 255.0);
  in.image = torch::from_blob(in.resized.data, {1, 1, t.net_height, t.net_width}, torch::kFloat).clone().to(device);
  return in;
}

// Descriptors rounded to `precision` (IEEE round to nearest, ties to even), still float32 tensors.
torch::Tensor InPrecision(const torch::Tensor& descriptors, DescriptorPrecision precision) {
  if (precision == DescriptorPrecision::kFloat32) return descriptors;
  return descriptors.to(torch::kHalf).to(torch::kFloat);
}

// [1, C, H/stride, W/stride] -> [H/stride, W/stride, C], unit norm per pixel.
DenseFeatures ToDenseFeatures(const torch::Tensor& map, int stride) {
  CheckShape(map, {1, -1, -1, -1}, "dense features");
  const torch::Tensor hwc =
      torch::nn::functional::normalize(map, torch::nn::functional::NormalizeFuncOptions().dim(1))[0]
          .permute({1, 2, 0})
          .contiguous()
          .cpu();
  DenseFeatures out;
  out.height = static_cast<int>(hwc.size(0));
  out.width = static_cast<int>(hwc.size(1));
  out.channels = static_cast<int>(hwc.size(2));
  out.stride = stride;
  out.data.assign(hwc.data_ptr<float>(), hwc.data_ptr<float>() + hwc.numel());
  return out;
}

}  // namespace

ExtractedFeatures SuperNCNMatcher::Extract(const cv::Mat& gray) { return ExtractUpright(gray, 0, nullptr); }

ExtractedFeatures SuperNCNMatcher::ExtractUpright(const cv::Mat& gray, int dense_stride, DenseFeatures* dense) {
  if (gray.empty() || gray.type() != CV_8UC1)
    throw std::invalid_argument("Extract needs an 8-bit single-channel image");
  torch::NoGradGuard no_grad;
  auto t0 = std::chrono::steady_clock::now();
  ExtractedFeatures out;
  out.transform = MakeResizeTransform(gray.cols, gray.rows, options_.max_image_size);
  const int W = out.transform.net_width, H = out.transform.net_height;
  const NetworkInput input = MakeNetworkInput(gray, out.transform, impl_->device);
  const cv::Mat& resized = input.resized;
  const torch::Tensor& image = input.image;
  times_.resize += SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  const FeatureNetworkOutput net = impl_->model->features->forward(image, dense_stride);
  auto internal = std::make_shared<ExtractedFeatures::Internal>();
  internal->descriptors_16 = InPrecision(net.descriptors, options_.descriptor_precision);  // [1, 256, H/16, W/16]
  CellKeypoints& k = internal->keypoints;
  if (options_.keypoint_mode == KeypointMode::kCellCentres) {
    k = CellCentreKeypoints(H / 16, W / 16);
  } else {
    cv::Mat prob = DetectorKeypointMap(impl_->model->features, resized, options_.keypoint_detector,
                                       options_.keypoint_adaptation_warps, net.keypoint_logits,
                                       options_.keypoint_adaptation_scale);
    if (options_.keypoint_map_blur > 0) {
      cv::GaussianBlur(prob, prob, cv::Size(), options_.keypoint_map_blur, options_.keypoint_map_blur,
                       cv::BORDER_REFLECT);
    }
    SuppressFlatRegions(resized, options_.min_keypoint_contrast, &prob);
    k = SelectCellKeypoints(std::vector<float>(prob.ptr<float>(), prob.ptr<float>() + H * W), H, W,
                            options_.keypoint_threshold, options_.keypoint_subpixel, options_.keypoint_nms_radius);
  }
  const torch::Tensor& source =
      options_.merge_descriptor == MergeDescriptor::kFine && options_.keypoint_mode == KeypointMode::kKeypoints
          ? net.features_8
          : net.descriptors;
  const torch::Tensor d =
      InPrecision(SampleUnitDescriptors(source, k.xy, W, H), options_.descriptor_precision).contiguous().cpu();
  k.dim = static_cast<int>(d.size(1));
  k.descriptors.assign(d.data_ptr<float>(), d.data_ptr<float>() + d.numel());
  // After the adaptation warps, so that the copy does not add to their peak memory.
  if (dense_stride > 0) *dense = ToDenseFeatures(net.dense, dense_stride);
  times_.encoder += SecondsSince(t0);

  out.keypoints.reserve(k.xy.size());
  for (int i = 0; i < k.size(); ++i) {
    const cv::Point2d p = NetworkToColmap(out.transform, {k.xy[2 * i], k.xy[2 * i + 1]});
    out.keypoints.push_back(static_cast<float>(p.x));
    out.keypoints.push_back(static_cast<float>(p.y));
  }
  out.scores = k.score;
  if (options_.sift_max_features > 0) {
    // On the network's image, so that the network and SIFT see the same pixels at the same size.
    t0 = std::chrono::steady_clock::now();
    cv::Mat gray8;
    resized.convertTo(gray8, CV_8U, 255.0);
    SiftKeypoints sift = DetectSift(gray8, options_.sift_max_features);
    for (int i = 0; i < sift.size(); ++i) {
      const cv::Point2d p = NetworkToColmap(out.transform, {sift.xy[2 * i], sift.xy[2 * i + 1]});
      out.keypoints.push_back(static_cast<float>(p.x));
      out.keypoints.push_back(static_cast<float>(p.y));
    }
    out.scores.insert(out.scores.end(), sift.response.begin(), sift.response.end());
    internal->sift_descriptors = std::move(sift.descriptors);
    times_.sift += SecondsSince(t0);
  }
  out.internal = internal;
  return out;
}

ExtractedFeatures SuperNCNMatcher::Extract(const cv::Mat& stored, int exif_orientation) {
  return Extract(stored, exif_orientation, 0, nullptr);
}

ExtractedFeatures SuperNCNMatcher::Extract(const cv::Mat& stored, int exif_orientation, int dense_stride,
                                           DenseFeatures* dense) {
  if (dense_stride != 0 && dense == nullptr) throw std::invalid_argument("Extract: dense_stride without an output");
  if (exif_orientation < 2 || exif_orientation > 8) return ExtractUpright(stored, dense_stride, dense);
  ExtractedFeatures f = ExtractUpright(ToUpright(stored, exif_orientation), dense_stride, dense);
  for (size_t i = 0; i + 1 < f.keypoints.size(); i += 2) {
    const cv::Point2d p =
        UprightToStored(exif_orientation, stored.cols, stored.rows, {f.keypoints[i], f.keypoints[i + 1]});
    f.keypoints[i] = static_cast<float>(p.x);
    f.keypoints[i + 1] = static_cast<float>(p.y);
  }
  f.transform.original_width = stored.cols;
  f.transform.original_height = stored.rows;
  return f;
}

DenseFeatures SuperNCNMatcher::ExtractDenseFeatures(const cv::Mat& stored, int exif_orientation, int stride) {
  if (stored.empty() || stored.type() != CV_8UC1) {
    throw std::invalid_argument("ExtractDenseFeatures needs an 8-bit single-channel image");
  }
  torch::NoGradGuard no_grad;
  const cv::Mat gray = exif_orientation >= 2 && exif_orientation <= 8 ? ToUpright(stored, exif_orientation) : stored;
  const ResizeTransform t = MakeResizeTransform(gray.cols, gray.rows, options_.max_image_size);
  const torch::Tensor image = MakeNetworkInput(gray, t, impl_->device).image;  // as Extract() sees it
  return ToDenseFeatures(impl_->model->features->dense_features(image, stride), stride);
}

MatchedKeypoints SuperNCNMatcher::Match(const ExtractedFeatures& a, const ExtractedFeatures& b) {
  if (!a.internal || !b.internal) throw std::invalid_argument("Match needs features from Extract()");
  torch::NoGradGuard no_grad;
  auto t0 = std::chrono::steady_clock::now();
  const torch::Tensor& dA = a.internal->descriptors_16;
  const torch::Tensor& dB = b.internal->descriptors_16;
  std::vector<CellMatch> cells;
  if (options_.consensus == ConsensusMode::kSparse) {
    SparseConsensusOptions sparse;
    sparse.num_neighbours = options_.consensus_neighbours;
    SparseVolume volume = KnnCorrelation(dA, dB, sparse);
    times_.search += SecondsSince(t0);
    t0 = std::chrono::steady_clock::now();
    volume = SparseConsensus(impl_->model->nc, std::move(volume), sparse.block_sites);
    cells = SparseMutualCellMatches(volume, options_.min_cell_score);
  } else {
    cells = MutualCellMatches(ConsensusCorrelation(impl_->model->nc, dA, dB), options_.min_cell_score);
  }
  times_.nc += SecondsSince(t0);

  t0 = std::chrono::steady_clock::now();
  MatchedKeypoints out;
  out.num_cell_matches = static_cast<int>(cells.size());
  const CellKeypoints& ka = a.internal->keypoints;
  const CellKeypoints& kb = b.internal->keypoints;
  for (const KeypointMatch& m : MergeCellMatches(cells, ka, kb, MergeOptionsOf(options_))) {
    out.matches.emplace_back(m.idx_a, m.idx_b);
    out.scores.push_back(m.score);
  }
  KeepLocallyConsistent(ka, kb, &out);
  times_.merge += SecondsSince(t0);
  AppendSiftMatches(a, b, &out);
  return out;
}

void SuperNCNMatcher::AppendSiftMatches(const ExtractedFeatures& a, const ExtractedFeatures& b,
                                        MatchedKeypoints* matches) {
  if (options_.sift_max_features == 0) return;
  const auto t0 = std::chrono::steady_clock::now();
  // Indices into the one keypoint list: SIFT's keypoints come after the network's.
  const auto offset_a = static_cast<uint32_t>(a.internal->keypoints.size());
  const auto offset_b = static_cast<uint32_t>(b.internal->keypoints.size());
  MatchedKeypoints sift;
  const auto pairs = MatchSiftDescriptors(a.internal->sift_descriptors, b.internal->sift_descriptors,
                                          options_.sift_max_ratio, &sift.scores);
  for (const auto& [i, j] : pairs) sift.matches.emplace_back(i + offset_a, j + offset_b);
  bool keep_network = true, keep_sift = true;
  if (options_.sift_combination == SiftCombination::kBetterModel) {
    const int network_inliers = FundamentalInliersOf(a, b, *matches), sift_inliers = FundamentalInliersOf(a, b, sift);
    keep_network = network_inliers >= sift_inliers;
    keep_sift = !keep_network;
  }
  if (!keep_network) {
    matches->matches.clear();
    matches->scores.clear();
  }
  if (keep_sift) {
    matches->matches.insert(matches->matches.end(), sift.matches.begin(), sift.matches.end());
    matches->scores.insert(matches->scores.end(), sift.scores.begin(), sift.scores.end());
  }
  times_.sift += SecondsSince(t0);
}

int SuperNCNMatcher::FundamentalInliersOf(const ExtractedFeatures& a, const ExtractedFeatures& b,
                                          const MatchedKeypoints& matches) const {
  std::vector<cv::Point2f> pa, pb;
  for (const auto& [ia, ib] : matches.matches) {
    pa.emplace_back(a.keypoints[2 * ia], a.keypoints[2 * ia + 1]);
    pb.emplace_back(b.keypoints[2 * ib], b.keypoints[2 * ib + 1]);
  }
  return FundamentalInliers(pa, pb, options_.sift_combination_max_error);
}

void SuperNCNMatcher::KeepLocallyConsistent(const CellKeypoints& ka, const CellKeypoints& kb,
                                            MatchedKeypoints* matches) const {
  if (!options_.local_consistency.enabled()) return;
  LocalConsistencyOptions consistency = options_.local_consistency;
  consistency.num_threads = ResolveThreads(options_.num_threads);
  std::vector<float> xy_a, xy_b;  // [N, 2] network grid
  for (const auto& [ia, ib] : matches->matches) {
    xy_a.insert(xy_a.end(), {ka.xy[2 * ia], ka.xy[2 * ia + 1]});
    xy_b.insert(xy_b.end(), {kb.xy[2 * ib], kb.xy[2 * ib + 1]});
  }
  const std::vector<bool> consistent = LocallyConsistentMatches(xy_a, xy_b, consistency);
  MatchedKeypoints out;
  out.num_cell_matches = matches->num_cell_matches;
  std::vector<std::pair<int, int>> kept;
  for (size_t i = 0; i < consistent.size(); ++i) {
    if (!consistent[i]) continue;
    out.matches.push_back(matches->matches[i]);
    out.scores.push_back(matches->scores[i]);
    kept.emplace_back(static_cast<int>(matches->matches[i].first), static_cast<int>(matches->matches[i].second));
  }
  if (options_.guided_min_similarity <= 1) {
    for (const GuidedMatch& g : GuidedMatches(ka.xy, kb.xy, kept, ka.descriptors.data(), kb.descriptors.data(), ka.dim,
                                              consistency, options_.guided_min_similarity)) {
      out.matches.emplace_back(static_cast<uint32_t>(g.idx_a), static_cast<uint32_t>(g.idx_b));
      out.scores.push_back(g.similarity);
    }
  }
  *matches = std::move(out);
}

MatchedKeypoints SuperNCNMatcher::MatchMutualNearest(const ExtractedFeatures& a, const ExtractedFeatures& b) {
  if (!a.internal || !b.internal) throw std::invalid_argument("MatchMutualNearest needs features from Extract()");
  torch::NoGradGuard no_grad;
  const auto t0 = std::chrono::steady_clock::now();
  const CellKeypoints& ka = a.internal->keypoints;
  const CellKeypoints& kb = b.internal->keypoints;
  MatchedKeypoints out;
  if (ka.size() == 0 || kb.size() == 0) return out;
  if (ka.dim != kb.dim) throw std::invalid_argument("MatchMutualNearest: descriptor dimensions differ");
  const auto da = torch::from_blob(const_cast<float*>(ka.descriptors.data()), {ka.size(), ka.dim}, torch::kFloat);
  const auto db = torch::from_blob(const_cast<float*>(kb.descriptors.data()), {kb.size(), kb.dim}, torch::kFloat);
  const torch::Tensor sim = torch::matmul(da, db.t());  // [Na, Nb], cosine similarity of unit descriptors
  const auto [best_ab_score, best_ab] = sim.max(1);
  const torch::Tensor best_ba = std::get<1>(sim.max(0));
  const auto ab = best_ab.accessor<int64_t, 1>();
  const auto ba = best_ba.accessor<int64_t, 1>();
  const auto score = best_ab_score.accessor<float, 1>();
  for (int64_t i = 0; i < ab.size(0); ++i) {
    if (ba[ab[i]] != i) continue;
    out.matches.emplace_back(static_cast<uint32_t>(i), static_cast<uint32_t>(ab[i]));
    out.scores.push_back(score[i]);
  }
  KeepLocallyConsistent(ka, kb, &out);
  times_.merge += SecondsSince(t0);
  AppendSiftMatches(a, b, &out);
  return out;
}

}  // namespace superncn
