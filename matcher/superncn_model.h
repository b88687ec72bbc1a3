// The whole SuperNCN model (stage 1 feature network + stage 2 neighbourhood consensus) and its checkpoint file.
//
// Checkpoint format (version 1): a libtorch archive (torch::serialize::OutputArchive, a zip) holding
//  - "metadata": a JSON string {"format": "superncn-checkpoint", "format_version": 1, "architecture": {...},
//    "provenance": {...}, "trained": bool}
//  - one tensor per parameter and per buffer (BatchNorm's running statistics, architecture "batch_norm": true), named
//    as in the module tree ("features.encoder.conv1a.weight", "features.encoder.bn1a.running_mean", ...).
// Loading reads the architecture from the metadata, builds the model, and checks every name and shape.
#pragma once

#include <torch/torch.h>

#include <string>

#include "matcher/feature_network.h"
#include "matcher/neighbourhood_consensus.h"
#include "util/input_error.h"

namespace superncn {

struct ModelArchitecture {
  FeatureNetworkOptions features;
  NeighbourhoodConsensusOptions nc;
  void Check() const;
};

// Where the weights came from (the model card repeats it).
struct ModelProvenance {
  std::string command;  // the exact training command
  std::string data;     // folders and image counts
  std::string commit;   // git commit of the trainer
  std::string notes;    // iterations, wall time, hardware
};

class SuperNCNModelImpl : public torch::nn::Module {
 public:
  explicit SuperNCNModelImpl(const ModelArchitecture& architecture);
  const ModelArchitecture& architecture() const { return architecture_; }

  FeatureNetwork features{nullptr};
  NeighbourhoodConsensus nc{nullptr};

 private:
  ModelArchitecture architecture_;
};
TORCH_MODULE(SuperNCNModel);

struct LoadedModel {
  SuperNCNModel model{nullptr};
  ModelProvenance provenance;
  bool trained = false;  // false for a randomly initialised model saved by tests
};

// A weights file that is missing or not a SuperNCN checkpoint of this layout; the message names the file.
class CheckpointError : public InputError {
 public:
  using InputError::InputError;
};

void SaveCheckpoint(const std::string& path, SuperNCNModel& model, const ModelProvenance& provenance, bool trained);
// Throws CheckpointError naming the file and what is wrong (missing/unexpected tensor, shape, format).
LoadedModel LoadCheckpoint(const std::string& path);

}  // namespace superncn
