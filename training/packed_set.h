// A stage-1 training set packed into one libtorch archive, for machines without OpenCV (the GPU trainer): grayscale
// images resized and centre-cropped to one size, their teacher keypoints, domains and cameras. Packed by the OpenCV
// pipeline (PackTrainingSet, superncn_pack_training_set), read and sampled here with libtorch alone.
#pragma once

#include <torch/torch.h>

#include <random>
#include <string>

#include "training/dataset_options.h"
#include "training/stage1.h"

namespace superncn {

struct PackedTrainingSet {
  torch::Tensor images;     // [N, H, W] uint8 gray
  torch::Tensor keypoints;  // [N, K, 2] int16 teacher keypoints (pixel centres at integers); rows past the count unused
  torch::Tensor num_keypoints;  // [N] int64
  torch::Tensor domains;        // [N] int64 (Domain)
  torch::Tensor cameras;        // [N] int64: webcam folder index, -1 for photos
  std::string description;      // the folders and counts it was packed from

  int64_t size() const { return images.defined() ? images.size(0) : 0; }
  // Throws std::invalid_argument naming the first field that does not fit.
  void Check() const;
};

void SavePackedTrainingSet(const PackedTrainingSet& set, const std::string& path);
// Throws std::runtime_error naming the file and the problem.
PackedTrainingSet LoadPackedTrainingSet(const std::string& path);

// Stage-1 batches from a pack, drawn as TrainingSet draws them from folders: half the pairs from webcams (two
// captures of one camera in the same crop, B warped) when there are any, the rest photo pairs (a crop and its warp,
// B given a synthetic night / fog / snow with options.synthetic_domain_probability); photometric distortion on both.
// Crops of options.crop_width x crop_height (<= the packed size) at random positions.
class PackedSampler {
 public:
  PackedSampler(PackedTrainingSet set, const DatasetOptions& options);
  Stage1Batch Sample(int pairs, std::mt19937* rng) const;

 private:
  Stage1Pair PhotoPair(int64_t index, std::mt19937* rng) const;
  Stage1Pair WebcamPair(int64_t a, int64_t b, std::mt19937* rng) const;
  PackedTrainingSet set_;
  DatasetOptions options_;
  std::vector<int64_t> photos_;
  std::vector<std::vector<int64_t>> cameras_;  // image indices per camera with >= 2 captures
};

}  // namespace superncn
