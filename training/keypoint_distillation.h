// Distils a model's keypoint map under homographic adaptation (the average over seeded warps that inference pays
// one encoder pass a warp for, matcher/keypoint_map.h) into its keypoint decoder alone, so that one pass gives it.
// The encoder and its BatchNorm statistics stay as they are (the descriptors, the domain invariance and NC with
// them), so the encoder's features_8 of every training image are computed once and cached; the decoder learns the
// adapted map's 65-way distribution per 8x8 cell (soft cross-entropy), from the clean image's features and from
// those of photometrically or synthetically degraded copies of it (the adapted map of the clean image is the target
// of both: the points that hold across warps, found also where the image is dark or foggy).
#pragma once

#include <torch/torch.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "training/dataset_options.h"
#include "util/choices.h"

namespace superncn {

// What of the teacher the student trains.
enum class DistillationStudent {
  kDecoder,  // the keypoint decoder alone, over the frozen encoder's cached features_8
  kConv3,    // the conv3 block and the keypoint decoder, over the frozen conv1-conv2 blocks' cached 1/4 features: a
             // keypoint branch (inference runs the teacher's conv3 for the descriptors and the student's for the map)
};
// Its names: "decoder", "conv3". Parse throws std::invalid_argument listing them.
DistillationStudent ParseDistillationStudent(const std::string& name);

struct KeypointDistillationOptions {
  // The training images (validation photos excluded; the webcam and multi-view folders as given).
  DatasetOptions data;
  // The model whose adapted map is the target and whose encoder stays frozen.
  std::string teacher_model;
  // What trains (above).
  DistillationStudent student = DistillationStudent::kDecoder;
  // With kConv3: a model with a keypoint branch (an earlier run's output) whose branch goes on training; empty: the
  // branch starts as a copy of the teacher's conv3 block.
  std::string student_init;
  // The checkpoint written: the teacher with its keypoint decoder (and with kConv3 its conv3 block) distilled.
  std::string output_model;
  // Folder of the log (distill_log.csv) and of the agreement summary.
  std::string run_dir;
  // Warps of the teacher's adaptation (inference's default).
  int teacher_warps = 8;
  // Size the images are centre-cropped to (multiples of 16).
  int width = 480;
  int height = 320;
  // Images used (0: all), drawn with `seed`.
  int max_images = 0;
  // Degraded copies of each image whose features also learn the clean image's target.
  int degraded_copies = 1;
  // Warped copies of each image (the project's random homography, util/homography.h, each degraded half of the
  // time) whose features learn the clean image's target warped the same way: a one-pass map that follows the scene.
  int warped_copies = 0;
  // Weight in [0, 1] of a webcam image's folder in its target: the target is this share of the mean of the adapted
  // maps of the folder's training images (a static camera: the points that hold across times and weather) and the
  // rest its own adapted map; photos keep their own. 0: every image its own.
  double webcam_mean_weight = 0;
  // Share of the images held out of the distillation to measure the agreement with the target.
  double holdout_fraction = 0.1;
  // Adam steps and their batch of cached images.
  int steps = 2000;
  int batch = 16;
  // Adam's learning rate, cosine-decayed to lr_final_fraction of it.
  double learning_rate = 1e-3;
  double lr_final_fraction = 0.05;
  // libtorch threads.
  int num_threads = 2;
  // Seed of the image draw, the degradations and the batches.
  unsigned seed = 0;

  // Throws std::invalid_argument naming the first bad field.
  void Check() const;
};

// How closely a keypoint decoder's one-pass map follows the adapted map on held-out images: over the cells where the
// adapted map is strongest (its top quarter), the share whose argmax pixel is within 1 px of the adapted map's
// (chebyshev), and the soft cross-entropy against it; with `valid` ([B, 1, h, w], 1 where a cell counts), over the
// valid cells only.
struct DistillationAgreement {
  double argmax_within_1px = 0;
  double cross_entropy = 0;
  int cells = 0;
};

struct KeypointDistillationResult {
  DistillationAgreement before, after;    // the held-out clean images
  DistillationAgreement before_degraded;  // their degraded copies
  DistillationAgreement after_degraded;
  DistillationAgreement before_warped;  // their warped copies, over the cells the warp fills
  DistillationAgreement after_warped;
  int train_images = 0, holdout_images = 0;
};

// The 65-way target of each 8x8 cell of an adapted keypoint map [B, 1, H, W] (the map's 64 pixels, the dustbin the
// rest of 1, renormalised where the average exceeds 1): [B, 65, H/8, W/8].
torch::Tensor AdaptedMapCellTargets(const torch::Tensor& adapted_map);

// Soft cross-entropy of logits [B, 65, h, w] against targets of the same shape, mean over cells; with `valid`
// ([B, 1, h, w] of 0 / 1), the mean over the valid cells.
torch::Tensor SoftCellCrossEntropy(const torch::Tensor& logits, const torch::Tensor& targets,
                                   const torch::Tensor& valid = {});

// Agreement of logits [B, 65, h, w] with targets (AdaptedMapCellTargets) of the same shape (valid: as above).
DistillationAgreement MeasureAgreement(const torch::Tensor& logits, const torch::Tensor& targets,
                                       const torch::Tensor& valid = {});

// Each map blended with the mean map of its camera: weight * the mean of maps[j] over the j with cameras[j] ==
// cameras[i] and counts[j] (the training images; none: no blend) + (1 - weight) * maps[i]; cameras[i] < 0 (a photo)
// keeps maps[i]. All maps CV_32F of one size. Throws std::invalid_argument for mismatched sizes or a weight
// outside [0, 1].
std::vector<cv::Mat> BlendWithCameraMeans(const std::vector<cv::Mat>& maps, const std::vector<int>& cameras,
                                          const std::vector<bool>& counts, double weight);

// The cells of a width x height image that a warp by H (image pixel -> warped pixel, centres at integers) fills
// with image content at least `margin` px from its border (the network sees the black border as an edge):
// [1, 1, height / 8, width / 8] of 0 / 1.
torch::Tensor WarpedValidCells(const cv::Matx33d& H, int width, int height, int margin);

// Runs the distillation and writes output_model and run_dir/distill_log.csv. Throws std::invalid_argument for bad
// options and CheckpointError / InputFileError naming a file that cannot be read.
KeypointDistillationResult DistillKeypointDecoder(const KeypointDistillationOptions& options,
                                                  const std::string& command_line);

}  // namespace superncn
