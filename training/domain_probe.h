// The domain probe of the ablation: does a frozen encoder still say which condition an image was taken in?
// A fresh domain classifier (the trainer's architecture) is trained on the frozen 1/16 encoder features of labelled
// images and tested on held-out ones. With a working gradient reversal layer its test accuracy should stay near
// chance; without one, clearly above. Labels: real webcam domains from capture times and synthetic conditions
// (day / night / fog / snow) applied to photos.
#pragma once

#include <string>
#include <vector>

namespace superncn {

struct DomainProbeOptions {
  // The model whose encoder is probed (a SuperNCN checkpoint).
  std::string model_path;
  // Photos: training photos train the probe, the seeded held-out 10 % test it (the trainer's split).
  std::vector<std::string> photo_dirs;
  // Static cameras whose captures train the probe, and those that test it (e.g. the held-out courbevoie).
  std::vector<std::string> train_webcam_dirs, test_webcam_dirs;
  // Training photos used (seeded subset; 0 = all).
  int max_train_photos = 120;
  // Share and seed of the photo hold-out (as the trainer's).
  double validation_fraction = 0.1;
  unsigned split_seed = 42;
  // Probe input size (the stage-1 crop size).
  int width = 256, height = 192;
  // Probe training.
  int epochs = 60;
  int batch = 32;
  double learning_rate = 1e-3;
  unsigned seed = 5;
  int num_threads = 2;

  void Check() const;
};

struct DomainProbeResult {
  int num_train = 0, num_test = 0;
  double train_accuracy = 0, test_accuracy = 0;
  double chance = 0;             // share of the most frequent test label
  std::vector<int> test_counts;  // per domain
};

DomainProbeResult RunDomainProbe(const DomainProbeOptions& options);

}  // namespace superncn
