// The SuperNCN matcher facade: Extract() once per image (cacheable), Match() per pair.
// Torch-free header, so the database and command code never see libtorch. Not thread-safe: one instance per thread
// (libtorch itself uses num_threads for its kernels).
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "matcher/cell_keypoints.h"
#include "matcher/coordinates.h"
#include "matcher/corner_map.h"
#include "matcher/local_consistency.h"
#include "util/choices.h"
#include "util/parallel.h"

namespace superncn {

// More kernel threads than this is a typo, not a machine.
inline constexpr int kMaxThreads = 256;
// More SIFT features than this per image is a typo (COLMAP's default is 8192).
inline constexpr int kMaxSiftFeatures = 65536;

// How stage 2 runs. kSparse: NC on each cell's k most similar cells of the other image, in both directions
// (matcher/sparse_consensus.h, Sparse-NCNet); kDense: NC on the full 4D volume (the paper; its time and memory grow
// with the fourth power of the image side).
enum class ConsensusMode { kSparse, kDense };
// Its names: "sparse" / "dense". Parse throws std::invalid_argument listing them.
const ChoiceTable<ConsensusMode>& ConsensusModeChoices();
ConsensusMode ParseConsensusMode(const std::string& name);
std::string ConsensusModeName(ConsensusMode mode);

// Which keypoints are matched. kKeypoints: up to 4 per 16x16 cell by the keypoint map, matched by the merge;
// kCellCentres: the plain coarse NC matches at cell centres (an ablation).
enum class KeypointMode { kKeypoints, kCellCentres };
// Its names: "keypoints" / "cell_centres". Parse throws std::invalid_argument listing them.
const ChoiceTable<KeypointMode>& KeypointModeChoices();
KeypointMode ParseKeypointMode(const std::string& name);
std::string KeypointModeName(KeypointMode mode);

// How SIFT's matches join the network's (sift_max_features). kUnion: both, and verification's RANSAC decides;
// kBetterModel: per pair, the set whose fundamental matrix has more inliers (sift_features.h FundamentalInliers).
enum class SiftCombination { kUnion, kBetterModel };
// Its names: "union" / "better_model". Parse throws std::invalid_argument listing them.
const ChoiceTable<SiftCombination>& SiftCombinationChoices();
SiftCombination ParseSiftCombination(const std::string& name);
std::string SiftCombinationName(SiftCombination combination);

// The precision of the descriptors Extract() returns (the 1/16 map NC reads and the merge's descriptors): kFloat16
// rounds them to IEEE half precision, and the features file stores them in half the bytes, losslessly; the
// computation stays in float32.
enum class DescriptorPrecision { kFloat32, kFloat16 };
// Its names: "float32" / "float16". Parse throws std::invalid_argument listing them.
const ChoiceTable<DescriptorPrecision>& DescriptorPrecisionChoices();
DescriptorPrecision ParseDescriptorPrecision(const std::string& name);
std::string DescriptorPrecisionName(DescriptorPrecision precision);

// The merge's descriptor. kFine: the encoder's 1/8 features, sampled bilinearly; kCoarse: the 1/16 descriptor map.
enum class MergeDescriptor { kFine, kCoarse };
// Its names: "fine" / "coarse". Parse throws std::invalid_argument listing them.
const ChoiceTable<MergeDescriptor>& MergeDescriptorChoices();
MergeDescriptor ParseMergeDescriptor(const std::string& name);
std::string MergeDescriptorName(MergeDescriptor descriptor);

struct SuperNCNMatcherOptions {
  // Long side of the image the network sees (never upscaled; both sides rounded to multiples of 16).
  int max_image_size = 1600;
  // Keypoints whose probability is below this are dropped (0: keep all 4 per 16x16 cell).
  float keypoint_threshold = 0.0f;
  // No keypoints where the image is flat: its 9 x 9 window's standard deviation below this many gray levels (of 255;
  // keypoint_map.h SuppressFlatRegions). So a blank image has none (0: off).
  float min_keypoint_contrast = 0.2f;
  // Sub-pixel keypoint position around the argmax (cell_keypoints.h). Off: parabola raises the dev score but fails
  // the Sacre-Coeur acceptance test (models/MODEL_CARD.md).
  SubpixelMethod keypoint_subpixel = SubpixelMethod::kNone;
  // Keypoints must be maxima of the keypoint map within this radius (cell_keypoints.h SelectCellKeypoints; 0: the
  // paper's quadrant argmax).
  int keypoint_nms_radius = 3;
  // The keypoint map the cell keypoints are picked from (corner_map.h): the network's, the Shi-Tomasi teacher's or
  // their product.
  KeypointDetector keypoint_detector = KeypointDetector::kNetwork;
  // Homographic adaptation of the keypoint map (keypoint_adaptation.h): the map is averaged over the image and this
  // many seeded warps of it before the keypoints are picked (0: off). Each warp is one more pass of the encoder's
  // first three blocks. Off: the default model's keypoint branch learnt the adapted map of 8 warps in one pass
  // (models/MODEL_CARD.md, "How the inference defaults were chosen").
  int keypoint_adaptation_warps = 0;
  // The adaptation warps are rendered at this share of the network image's sides (each pass costs its square).
  double keypoint_adaptation_scale = 1.0;
  // Sigma in pixels of a Gaussian that smooths the keypoint map before the keypoints are picked (0: off), as the
  // adaptation's resampled warps smooth their average: one pass's map is peaky.
  float keypoint_map_blur = 1.5f;
  // Sparse or dense neighbourhood consensus.
  ConsensusMode consensus = ConsensusMode::kSparse;
  // Sparse consensus: each cell keeps this many most similar cells of the other image (Sparse-NCNet's k).
  int consensus_neighbours = 10;
  // NC cell matches whose softmax score is below this are dropped.
  float min_cell_score = 0.0f;
  // Keypoints by the keypoint map and the merge, or the cell centres.
  KeypointMode keypoint_mode = KeypointMode::kKeypoints;
  // Descriptor of the merge step.
  MergeDescriptor merge_descriptor = MergeDescriptor::kFine;
  // Cells around the matched cell of B searched in the merge (0: matched cell only, 1: 3x3 block).
  int neighbour_radius = 1;
  // Lowe's ratio among a keypoint's merge candidates (1: off, mutual nearest neighbours only). Off by default: on the
  // dev sets (v4, 480 px) 0.9 raises MMA@3 by 0.05-0.08 but keeps 40 % of the correct matches, which verification and
  // the mapper's initialisation (>= 100 inliers) need; 0.9 suits precision-first uses (homographies, localisation).
  float merge_max_ratio = 1.0f;
  // Keypoint matches must agree with a local affine map fitted to their neighbouring matches (local_consistency.h);
  // max_residual 0 turns it off.
  LocalConsistencyOptions local_consistency;
  // Guided matching after the filter (local_consistency.h GuidedMatches): unmatched keypoints of A predicted into B
  // by the local affine map, paired with a B keypoint within local_consistency.max_residual px whose descriptor
  // similarity is >= guided_min_similarity (> 1: off). 0.6 on the dev sets (v4, 480 px): 1.9-2.2x the correct
  // matches of the paper's merge and the most homographies within 10 px; off (2) keeps the filter's precision.
  float guided_min_similarity = 0.6f;
  // SIFT keypoints beside the network's (sift_features.h), up to this many per image (COLMAP's default: 8192), in
  // the same keypoint list after them, matched by mutual nearest neighbour and ratio; verification sees both. SIFT
  // solves the scale changes and in-plane rotations the network's consensus loses (0: the network alone).
  int sift_max_features = 8192;
  // Lowe's ratio of the SIFT matches (COLMAP's SiftMatching.max_ratio).
  float sift_max_ratio = 0.8f;
  // How the SIFT matches join the network's.
  SiftCombination sift_combination = SiftCombination::kUnion;
  // kBetterModel: a match is an inlier within this many pixels of the original image from its epipolar line
  // (COLMAP's verification: 4).
  float sift_combination_max_error = 4.0f;
  // Precision of the descriptors (and of the features file's copy of them).
  DescriptorPrecision descriptor_precision = DescriptorPrecision::kFloat32;
  // Threads of libtorch's kernels and of the match filter (kAllCores: every core, as COLMAP's -1).
  int num_threads = kAllCores;
  // "cpu" or "cuda" (a CUDA build of libtorch).
  std::string device = "cpu";

  // Throws std::invalid_argument naming the field.
  void Check() const;
  // The options that change Extract()'s output, and those that change Match()'s, as "name=value" lines: files of
  // features and matches are stamped with them, so that a rerun with other options cannot mix the two.
  std::string ExtractionStamp() const;
  std::string MatchingStamp() const;
};

// Per-image features; opaque tensors stay inside the matcher.
struct ExtractedFeatures {
  ResizeTransform transform;
  // [N + M, 2] in COLMAP's convention ((0,0) = top-left corner of the original image): the network's N keypoints,
  // then M SIFT keypoints (sift_max_features).
  std::vector<float> keypoints;
  std::vector<float> scores;  // [N + M] keypoint probability, then DoG response
  struct Internal;
  std::shared_ptr<const Internal> internal;
  int num_keypoints() const { return static_cast<int>(scores.size()); }
};

// Everything Match() needs of one image as plain arrays, for a features file on disk (colmap_plugin/feature_files.h).
struct FeatureArrays {
  ResizeTransform transform;
  std::vector<float> keypoints;          // [N + M, 2] COLMAP's convention: the network's, then SIFT's
  std::vector<float> scores;             // [N + M]
  std::vector<float> network_xy;         // [N, 2] network pixel grid (centres at integers)
  std::vector<int32_t> cell;             // [N] 16x16 cell index, row * cells_w + col
  std::vector<float> merge_descriptors;  // [N, merge_dim], unit norm
  int merge_dim = 0;
  std::vector<float> descriptors_16;  // [C, cells_h, cells_w], the NC input
  int descriptor_channels = 0, cells_h = 0, cells_w = 0;
  std::vector<uint8_t> sift_descriptors;  // [M, 128] RootSIFT bytes of the SIFT keypoints
  int num_network_keypoints() const { return static_cast<int>(network_xy.size() / 2); }
  // Throws std::invalid_argument naming `where` when the sizes disagree with each other or with the transform.
  void Check(const std::string& where) const;
  // Check's part for the keypoints alone (keypoints, scores, network positions, cells, the transform): what a
  // refined file's entry holds.
  void CheckKeypoints(const std::string& where) const;
};

// The features without the keypoints whose pixel is 0 in `mask` (8-bit, the original image's size), as COLMAP's
// ImageReader masks images (its mask_path): sky, cars and people. Throws std::invalid_argument naming `where` when
// the mask is not 8-bit single-channel or its size differs from the image's.
FeatureArrays KeepKeypointsInMask(FeatureArrays arrays, const cv::Mat& mask, const std::string& where);

struct MatchedKeypoints {
  std::vector<std::pair<uint32_t, uint32_t>> matches;  // keypoint indices in a and b
  std::vector<float>
      scores;  // merge: NC cell score x descriptor similarity; guided, mutual-NN and SIFT matches: similarity
  int num_cell_matches = 0;  // mutual NC cell matches before the merge
};

// The encoder's dense features of one image, for keypoint refinement (refinement/featuremetric.h), on the network
// pixel grid of Extract() (same resize, same EXIF orientation).
struct DenseFeatures {
  int channels = 0, height = 0, width = 0;
  int stride = 4;           // network pixels per map pixel
  std::vector<float> data;  // [height, width, channels], unit norm per pixel
};

// Accumulated wall time per stage, in seconds (search: the sparse path's k-NN candidate search; the dense path's
// correlation counts as nc).
struct StageTimes {
  double resize = 0, encoder = 0, search = 0, nc = 0, merge = 0, sift = 0;
  void Add(const StageTimes& other) {
    resize += other.resize, encoder += other.encoder, search += other.search, nc += other.nc;
    merge += other.merge, sift += other.sift;
  }
};

class SuperNCNMatcher {
 public:
  // Loads the weights (a SuperNCN checkpoint). weights_path "" builds a randomly initialised model, which is refused
  // unless allow_untrained (tests only). Throws CheckpointError / std::invalid_argument with the reason.
  SuperNCNMatcher(const SuperNCNMatcherOptions& options, const std::string& weights_path, bool allow_untrained);
  ~SuperNCNMatcher();
  SuperNCNMatcher(const SuperNCNMatcher&) = delete;
  SuperNCNMatcher& operator=(const SuperNCNMatcher&) = delete;

  // gray: 8-bit single channel, any size.
  ExtractedFeatures Extract(const cv::Mat& gray);
  // gray as stored in its file, with the file's EXIF orientation (coordinates.h): the network sees it upright, the
  // keypoints are in the stored grid (COLMAP's) and transform's original size is the stored image's.
  ExtractedFeatures Extract(const cv::Mat& gray, int exif_orientation);
  // The same, and *dense = ExtractDenseFeatures(gray, exif_orientation, dense_stride) from the same encoder pass.
  ExtractedFeatures Extract(const cv::Mat& gray, int exif_orientation, int dense_stride, DenseFeatures* dense);
  MatchedKeypoints Match(const ExtractedFeatures& a, const ExtractedFeatures& b);
  // Dense features at `stride` 1, 2, 4 (the encoder's blocks before their pools) or 8 (the 1/8 encoder features),
  // with the image as Extract(stored, exif_orientation) sees it. Throws std::invalid_argument for another stride.
  DenseFeatures ExtractDenseFeatures(const cv::Mat& stored, int exif_orientation, int stride);
  // The "no NC" ablation: the same keypoints and merge descriptors, matched by mutual nearest neighbour over the
  // whole image, then the same local-consistency filter and guided matching as Match() (so only NC differs); with
  // local_consistency.max_residual 0 it is the paper's SuperPoint+KNN with this project's stage-1 network.
  MatchedKeypoints MatchMutualNearest(const ExtractedFeatures& a, const ExtractedFeatures& b);

  // Plain arrays of Extract()'s output and back (FromArrays checks them; throws std::invalid_argument).
  static FeatureArrays ToArrays(const ExtractedFeatures& features);
  ExtractedFeatures FromArrays(FeatureArrays arrays) const;

  const SuperNCNMatcherOptions& options() const { return options_; }
  const StageTimes& stage_times() const { return times_; }
  // The model's provenance line ("untrained" for a random model).
  std::string ModelDescription() const;
  // Identifies the weights: the checkpoint's file name and a hash of its bytes ("untrained, seed 0").
  const std::string& ModelFingerprint() const;

 private:
  // Extract() of an upright image; with dense_stride > 0 also its dense features (ExtractDenseFeatures).
  ExtractedFeatures ExtractUpright(const cv::Mat& gray, int dense_stride, DenseFeatures* dense);
  // SIFT's matches (options_.sift_max_features), appended with their indices after the network's keypoints.
  void AppendSiftMatches(const ExtractedFeatures& a, const ExtractedFeatures& b, MatchedKeypoints* matches);
  // Inliers of the fundamental matrix of `matches` (indices into a's and b's keypoints).
  int FundamentalInliersOf(const ExtractedFeatures& a, const ExtractedFeatures& b,
                           const MatchedKeypoints& matches) const;
  // The local-consistency filter and guided matching of `matches` (options_), in place.
  void KeepLocallyConsistent(const CellKeypoints& ka, const CellKeypoints& kb, MatchedKeypoints* matches) const;

  struct Impl;
  SuperNCNMatcherOptions options_;
  std::unique_ptr<Impl> impl_;
  StageTimes times_;
};

// File name of the shipped default model (models/ of the install or source tree).
inline constexpr const char* kDefaultModelFile = "superncn_v9_one_pass_v2.pt";
// The default weights: $SUPERNCN_WEIGHTS, else <kDefaultModelFile> in share/superncn/models of the install that holds
// the running binary (or of the configured prefix), else models/ of the source tree; "" if none.
std::string DefaultWeightsPath();
// A weights argument as given: an existing file as it is; a bare file name that is not a file here, the shipped
// model of that name (share/superncn/models of the install, else models/ of the source tree) when there is one, so
// `--weights superncn_v9.pt` finds the shipped 8-warp model; anything else unchanged (the load names it).
std::string ResolveWeightsPath(const std::string& weights);

}  // namespace superncn
