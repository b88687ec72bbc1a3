// Stage 1 of SuperNCN's training (paper section 4) on batches of tensors: detector cross-entropy against teacher
// keypoints, descriptor losses at 1/16 (the NC input) and 1/8 (the merge descriptor), and a domain classifier
// behind a gradient reversal layer. Needs only libtorch: the OpenCV pipeline (trainer.h, TrainingSet) and the
// libtorch-only packed set (packed_set.h, for GPU machines without OpenCV) both feed it Stage1Batch samplers.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "training/dataset_options.h"
#include "util/choices.h"
#include "util/domain.h"
#include "util/epipolar.h"
#include "util/homography.h"

namespace superncn {

// How the domain classifier pushes the encoder. kReversal (the paper, DANN): the reversed gradient of the
// classifier's cross-entropy. kConfusion (Tzeng et al. 2015): the encoder minimises the cross-entropy of the
// classifier's output against the uniform distribution while the classifier learns the true labels; a reversed
// gradient can be satisfied by flipping the condition, a uniform target only by removing it.
enum class DomainObjective { kReversal, kConfusion };
// Its names: "reversal", "confusion". Parse throws std::invalid_argument listing them.
const ChoiceTable<DomainObjective>& DomainObjectiveChoices();
DomainObjective ParseDomainObjective(const std::string& name);
std::string DomainObjectiveName(DomainObjective objective);

// The descriptor losses. kNce: InfoNCE over 1/16 cells and at the teacher keypoints on the 1/8 map (v2 on);
// kHinge: SuperPoint's hinge loss over 1/16 and 1/8 cells (v1).
enum class DescriptorLoss { kNce, kHinge };
// Its names: "nce", "hinge". Parse throws std::invalid_argument listing them.
const ChoiceTable<DescriptorLoss>& DescriptorLossChoices();
DescriptorLoss ParseDescriptorLoss(const std::string& name);
std::string DescriptorLossName(DescriptorLoss loss);

// The defaults are the shipped model's recipe (scripts/train.sh v9, its all-losses phase) but for the schedule (steps,
// the learning-rate decay, which phases set), which the script sets per phase; the earlier versions' commands there
// give every value they differ in.
struct Stage1Options {
  // Training images (the OpenCV pipeline reads the folders; both pipelines read crop size, warps, domain share).
  DatasetOptions data;
  // Total optimiser steps (a resumed run continues up to this).
  int steps = 3000;
  // Image pairs per step (each pair is two images).
  int batch_pairs = 2;
  // Adam learning rate.
  double learning_rate = 1e-3;
  // Train the domain classifier behind the gradient reversal layer (false: the ablation without it).
  bool domain_adaptation = true;
  // Final weight of the domain objective's loss on the encoder, either objective (ramped up as in DANN:
  // 2 / (1 + exp(-10 p)) - 1).
  double domain_weight = 4.0;
  // How the domain classifier pushes the encoder.
  DomainObjective domain_objective = DomainObjective::kConfusion;
  // Extra updates of the domain classifier per step, on the step's detached features with its own Adam (rate
  // domain_learning_rate): an adversary that keeps up with an encoder pushed hard by the reversed gradient.
  int domain_steps = 5;
  double domain_learning_rate = 1e-3;
  // Features (detached, with labels) of this many recent images kept for the adversary's extra steps, which then
  // train on a draw of domain_replay_batch of them instead of the step's 4: closer to the converged classifier the
  // probe is (0: the step's own features only).
  int domain_replay_size = 256;
  int domain_replay_batch = 32;
  // Weight the domain cross-entropy by inverse label frequency (running counts). Unweighted, an adversary that
  // predicts the majority domain (day: every photo's A side) is already at its optimum and reverses no signal.
  bool balanced_domain_loss = true;
  // From this step on the learning rate follows a cosine from learning_rate down to lr_final_fraction of it at
  // `steps` (0: constant throughout).
  int lr_decay_start = 0;
  double lr_final_fraction = 0.1;
  // Weight of the detector cross-entropy.
  double detector_weight = 4.0;
  // Weight of the 1/16 descriptor loss (the NC input); 0 with fine_descriptor_weight 0 trains the detector alone
  // (v7's first phase: an encoder pulled by the descriptor losses from the start does not learn to localise).
  double descriptor_weight = 1.0;
  // Weight of the 1/8 descriptor loss (the merge descriptor).
  double fine_descriptor_weight = 1.0;
  // Extra factor on both descriptor losses of the multi-view pairs (the epipolar InfoNCE, losses.h).
  double epipolar_weight = 1.0;
  // The descriptor losses.
  DescriptorLoss descriptor_loss = DescriptorLoss::kNce;
  // Softmax temperature of the InfoNCE losses.
  double nce_temperature = 0.1;
  // Width of the full-resolution stem.
  int stem_channels = 32;
  // BatchNorm after every 3x3 conv (FeatureNetworkOptions::batch_norm); fixed for the life of a run.
  bool batch_norm = true;
  // Keep the BatchNorm layers in inference mode (their running statistics fixed; their scales and shifts still
  // train). In training mode each layer normalises by its batch of 2 x batch_pairs images, which hides a condition's
  // global shift from the domain classifier that inference then shows; frozen, the classifier and the confusion loss
  // see the features inference computes. Needs batch_norm and trained statistics: a resumed run's or init_model's.
  bool freeze_batch_norm = false;
  // A SuperNCN model file (a shipped model, or another run's stage1.pt) whose feature network starts a new run (step
  // 0) instead of a random one: a fine-tune when the model's own run folder is gone. Its stem_channels and batch_norm
  // must equal the options'; its BatchNorm statistics count as trained (so freeze_batch_norm may be set at step 0);
  // the domain classifier and Adam start fresh. Ignored when the run resumes ("": random initialisation).
  std::string init_model;
  // Train the keypoint decoder alone, on init_model's (or the resumed run's) frozen encoder, whose BatchNorm stays in
  // inference mode: the descriptors, the domain invariance and the NC input stay bit for bit as they were; only the
  // detector learns (a self-labelling round, DatasetOptions::teacher_model). Needs both descriptor weights 0 and no
  // domain adaptation (nothing else could move), and a trained encoder.
  bool train_keypoint_decoder_only = false;
  // Save every this many steps.
  int checkpoint_every = 100;
  // Also save every this many seconds of wall time (0: off; the GPU script saves every minute).
  double checkpoint_every_seconds = 0;
  // Stop (after saving) once this session has trained this many seconds (0: no limit; `steps` still applies).
  double max_seconds = 0;
  // Folder of checkpoints, the CSV log and state.json.
  std::string run_dir;
  // libtorch threads.
  int num_threads = 2;
  // Seed of sampling and initialisation.
  unsigned seed = 1;
  // "cpu" or "cuda".
  std::string device = "cpu";

  void Check() const;
};

// One stage-1 batch of P pairs (B = a warp of A or of another capture of A's camera).
struct Stage1Batch {
  torch::Tensor images;                         // [2P, 1, H, W] float in [0, 1]: all A, then all B
  torch::Tensor detector_targets;               // [2P, H/8, W/8] int64 (DetectorTargets)
  torch::Tensor detector_valid;                 // [2P, H/8, W/8] float 0/1
  torch::Tensor valid_b;                        // [P, H, W] float 0/1: B pixels with warped content
  std::vector<Homography> homographies;         // P: A pixel -> B pixel
  std::vector<std::vector<float>> keypoints_a;  // P: A's teacher keypoints, [N, 2] flattened
  std::vector<std::vector<float>> keypoints_b;  // P: B's teacher keypoints, [N, 2] flattened
  // P: set for a multi-view pair (B another view of A's scene, its homography the identity and unused): the
  // descriptor losses are then the epipolar ones.
  std::vector<std::optional<FundamentalMatrix>> fundamentals;
  torch::Tensor domains;  // [2P] int64 (Domain)

  int pairs() const { return static_cast<int>(homographies.size()); }
  // Throws std::invalid_argument naming the first tensor whose shape does not fit.
  void Check(int height, int width) const;
};

// One pair before batching.
struct Stage1Pair {
  torch::Tensor a, b;                           // [H, W] float in [0, 1]
  torch::Tensor valid_b;                        // [H, W] float 0/1
  Homography H;                                 // A pixel -> B pixel
  std::optional<FundamentalMatrix> F;           // multi-view pairs (Stage1Batch::fundamentals)
  std::vector<float> keypoints_a, keypoints_b;  // teacher keypoints, [N, 2] flattened
  Domain domain_a = Domain::kDay, domain_b = Domain::kDay;
};
// Stacks pairs (all of one size) into a batch: detector targets from the keypoints, B's detector cells valid where
// wholly on warped content.
Stage1Batch MakeStage1Batch(const std::vector<Stage1Pair>& pairs);

// Draws one batch of `pairs` pairs.
using Stage1Sampler = std::function<Stage1Batch(int pairs, std::mt19937* rng)>;

// Cells of `cell` pixels that lie wholly on valid pixels: valid [N, H, W] -> [N, H/cell, W/cell] of 0/1.
torch::Tensor ValidCells(const torch::Tensor& valid, int cell);

// Stage 1's learning rate at `step` (0-based) of `steps`: constant before decay_start (0: never decays), then a cosine
// down to final_fraction x learning_rate at the last step.
double LearningRateAt(int step, int steps, double learning_rate, int decay_start, double final_fraction);

// Runs (or resumes) stage 1 on batches from `sampler`; writes <run_dir>/stage1.pt, the Adam state in two halves
// (stage1_adam_a.pt, stage1_adam_b.pt: each under 16 MB, what a GPU session may bring back), domain_classifier.pt,
// domain_optimizer.pt, state.json, log.csv.
// Returns the step reached.
int RunStage1(const Stage1Options& options, const Stage1Sampler& sampler);

// The run folders' state.json ({"step": 0} when missing) and its atomic rewrite.
nlohmann::json ReadRunState(const std::string& state_path);
// Checks, from <run_dir>/state.json alone, that the options can start or resume that run (its descriptor loss;
// freeze_batch_norm only on a trained run), before any data is loaded or file written. Returns the saved step.
int CheckStage1Resume(const Stage1Options& options);
void WriteRunState(const std::string& state_path, int step, const nlohmann::json& extra);

}  // namespace superncn
