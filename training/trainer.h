// The two training stages of SuperNCN (paper section 4), resumable from checkpoints, logging to CSV.
//  Stage 1 ("features"): Siamese pairs (image + random warp + photometric / synthetic-domain distortion; webcam
//    captures across conditions), detector cross-entropy against teacher keypoints, descriptor losses (InfoNCE by
//    default, hinge as an option) at 1/16 (the NC input) and 1/8 (the merge descriptor), and a domain classifier behind
//    a gradient reversal layer.
//  Stage 2 ("nc"): stage 1 frozen, its descriptors precomputed once; NCNet's weakly supervised loss
//    score(negatives) - score(positives), negatives by rolling the batch.
#pragma once

#include <string>

#include "matcher/superncn_model.h"
#include "training/dataset.h"
#include "training/stage1.h"

namespace superncn {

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
  // Train NC as the matcher's sparse path runs it (matcher/sparse_consensus.h): on each cell's sparse_neighbours
  // most similar cells, one pair at a time; false: on the dense 4D volume.
  bool sparse = false;
  int sparse_neighbours = 10;
  // Output folder (nc checkpoints and log) and the final model file.
  std::string run_dir;
  std::string output_model;
  // Provenance recorded in the final model.
  ModelProvenance provenance;
  int checkpoint_every = 100;
  int num_threads = 2;
  unsigned seed = 2;
  std::string device = "cpu";

  void Check() const;
};

// The OpenCV pipeline's samples as one stage-1 batch (crop height x width).
Stage1Batch ToStage1Batch(const std::vector<PairSample>& samples, int height, int width);

// Runs (or resumes) stage 1 on the folders of options.data (RunStage1 on TrainingSet samples); also writes
// <run_dir>/validation_photos.txt.
void TrainStage1(const Stage1Options& options);
// Runs (or resumes) stage 2; writes <run_dir>/nc_state.json, nc_log.csv and the final model.
void TrainNeighbourhoodConsensus(const NcOptions& options);

}  // namespace superncn
