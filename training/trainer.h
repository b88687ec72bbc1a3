// The two training stages of SuperNCN (paper section 4), resumable from checkpoints, logging to CSV.
//  Stage 1 ("features"): Siamese pairs (image + random warp + photometric / synthetic-domain distortion; webcam
//    captures across conditions), detector cross-entropy against teacher keypoints, descriptor hinge losses at 1/16
//    (the NC input) and 1/8 (the merge descriptor), and a domain classifier behind a gradient reversal layer.
//  Stage 2 ("nc"): stage 1 frozen, its descriptors precomputed once; NCNet's weakly supervised loss
//    score(negatives) - score(positives), negatives by rolling the batch.
#pragma once

#include <string>

#include "matcher/superncn_model.h"
#include "training/dataset.h"

namespace superncn {

struct Stage1Options {
  // Training images.
  DatasetOptions data;
  // Total optimiser steps (a resumed run continues up to this).
  int steps = 3000;
  // Image pairs per step (each pair is two images).
  int batch_pairs = 2;
  // Adam learning rate.
  double learning_rate = 5e-4;
  // Train the domain classifier behind the gradient reversal layer (false: the ablation without it).
  bool domain_adaptation = true;
  // Final weight of the reversed gradient (ramped up as in DANN: 2 / (1 + exp(-10 p)) - 1).
  double reversal_weight = 0.1;
  // Extra updates of the domain classifier per step, on the step's detached features with its own Adam (rate
  // domain_learning_rate): an adversary that keeps up with an encoder pushed hard by the reversed gradient.
  int domain_steps = 0;
  double domain_learning_rate = 1e-3;
  // Weight the domain cross-entropy by inverse label frequency (running counts). Unweighted, an adversary that
  // predicts the majority domain (day: every photo's A side) is already at its optimum and reverses no signal.
  bool balanced_domain_loss = true;
  // From this step on the learning rate follows a cosine from learning_rate down to lr_final_fraction of it at
  // `steps` (0: constant throughout).
  int lr_decay_start = 0;
  double lr_final_fraction = 0.1;
  // Weight of the 1/8 descriptor loss (the merge descriptor).
  double fine_descriptor_weight = 1.0;
  // "nce": InfoNCE over 1/16 cells and at the teacher keypoints on the 1/8 map (v2); "hinge": SuperPoint's hinge
  // loss over 1/16 and 1/8 cells (v1).
  std::string descriptor_loss = "nce";
  // Softmax temperature of the InfoNCE losses.
  double nce_temperature = 0.1;
  // Width of the full-resolution stem.
  int stem_channels = 32;
  // Save every this many steps.
  int checkpoint_every = 100;
  // Folder of checkpoints, the CSV log and state.json.
  std::string run_dir;
  // libtorch threads.
  int num_threads = 2;
  // Seed of sampling and initialisation.
  unsigned seed = 1;
  // "cpu" or "cuda".
  std::string device = "cpu";

  bool Check() const;
};

struct NcOptions {
  // Training images (the same folders as stage 1).
  DatasetOptions data;
  // The stage-1 checkpoint (stage1.pt of its run folder).
  std::string features_checkpoint;
  // Positive pairs whose descriptors are precomputed.
  int num_pairs = 400;
  // Steps and batch (pairs; negatives are the batch rolled by one).
  int steps = 600;
  int batch = 8;
  double learning_rate = 5e-4;
  // NC architecture.
  NeighbourhoodConsensusOptions nc;
  // Output folder (nc checkpoints and log) and the final model file.
  std::string run_dir;
  std::string output_model;
  // Provenance recorded in the final model.
  ModelProvenance provenance;
  int checkpoint_every = 100;
  int num_threads = 2;
  unsigned seed = 2;
  std::string device = "cpu";

  bool Check() const;
};

// Stage 1's learning rate at `step` (0-based) of `steps`: constant before decay_start (0: never decays), then a cosine
// down to final_fraction x learning_rate at the last step.
double LearningRateAt(int step, int steps, double learning_rate, int decay_start, double final_fraction);

// Runs (or resumes) stage 1; writes <run_dir>/stage1.pt, stage1_optimizer.pt, domain_classifier.pt, state.json, log.csv.
void TrainStage1(const Stage1Options& options);
// Runs (or resumes) stage 2; writes <run_dir>/nc_state.json, nc_log.csv and the final model.
void TrainNeighbourhoodConsensus(const NcOptions& options);

}  // namespace superncn
