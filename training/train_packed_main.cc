// superncn_train_packed: stage 1 on a packed training set (superncn_train pack) with libtorch alone, for GPU machines
// without OpenCV. The same Stage1Options and loop as `superncn_train features`; flags take the same names.
// Usage: superncn_train_packed --pack set.pt --run_dir DIR [--steps N] [--max_seconds S] [--device cuda] ...
#include <cstdlib>
#include <functional>
#include <iostream>
#include <map>
#include <string>

#include "training/packed_set.h"
#include "training/stage1.h"
#include "util/command_main.h"

namespace superncn {

int RunTrainPacked(int argc, char** argv) {
  Stage1Options o;
  std::string pack_path;
  const std::map<std::string, std::function<void(const std::string&)>> flags = {
      {"--pack", [&](const std::string& v) { pack_path = v; }},
      {"--run_dir", [&](const std::string& v) { o.run_dir = v; }},
      {"--steps", [&](const std::string& v) { o.steps = std::stoi(v); }},
      {"--batch_pairs", [&](const std::string& v) { o.batch_pairs = std::stoi(v); }},
      {"--learning_rate", [&](const std::string& v) { o.learning_rate = std::stod(v); }},
      {"--domain_adaptation", [&](const std::string& v) { o.domain_adaptation = std::stoi(v) != 0; }},
      {"--reversal_weight", [&](const std::string& v) { o.reversal_weight = std::stod(v); }},
      {"--detector_weight", [&](const std::string& v) { o.detector_weight = std::stod(v); }},
      {"--descriptor_weight", [&](const std::string& v) { o.descriptor_weight = std::stod(v); }},
      {"--fine_descriptor_weight", [&](const std::string& v) { o.fine_descriptor_weight = std::stod(v); }},
      {"--domain_objective", [&](const std::string& v) { o.domain_objective = v; }},
      {"--domain_steps", [&](const std::string& v) { o.domain_steps = std::stoi(v); }},
      {"--domain_replay_size", [&](const std::string& v) { o.domain_replay_size = std::stoi(v); }},
      {"--domain_replay_batch", [&](const std::string& v) { o.domain_replay_batch = std::stoi(v); }},
      {"--balanced_domain_loss", [&](const std::string& v) { o.balanced_domain_loss = std::stoi(v) != 0; }},
      {"--lr_decay_start", [&](const std::string& v) { o.lr_decay_start = std::stoi(v); }},
      {"--lr_final_fraction", [&](const std::string& v) { o.lr_final_fraction = std::stod(v); }},
      {"--batch_norm", [&](const std::string& v) { o.batch_norm = std::stoi(v) != 0; }},
      {"--freeze_batch_norm", [&](const std::string& v) { o.freeze_batch_norm = std::stoi(v) != 0; }},
      {"--crop_width", [&](const std::string& v) { o.data.crop_width = std::stoi(v); }},
      {"--crop_height", [&](const std::string& v) { o.data.crop_height = std::stoi(v); }},
      {"--checkpoint_every", [&](const std::string& v) { o.checkpoint_every = std::stoi(v); }},
      {"--checkpoint_every_seconds", [&](const std::string& v) { o.checkpoint_every_seconds = std::stod(v); }},
      {"--max_seconds", [&](const std::string& v) { o.max_seconds = std::stod(v); }},
      {"--num_threads", [&](const std::string& v) { o.num_threads = std::stoi(v); }},
      {"--seed", [&](const std::string& v) { o.seed = static_cast<unsigned>(std::stoul(v)); }},
      {"--device", [&](const std::string& v) { o.device = v; }},
      {"--init_model", [&](const std::string& v) { o.init_model = v; }},
      {"--train_keypoint_decoder_only", [&](const std::string& v) { o.train_keypoint_decoder_only = std::stoi(v) != 0; }},
  };
  for (int i = 1; i < argc; i += 2) {
    const auto it = flags.find(argv[i]);
    if (it == flags.end() || i + 1 >= argc) {
      std::cerr << "error: unknown flag or missing value: " << argv[i] << "\nflags:";
      for (const auto& [name, set] : flags) std::cerr << " " << name;
      std::cerr << "\n";
      return EXIT_FAILURE;
    }
    it->second(argv[i + 1]);
  }
  if (pack_path.empty()) throw std::invalid_argument("--pack is required");
  PackedTrainingSet set = LoadPackedTrainingSet(pack_path);
  std::cerr << "stage 1 (packed): " << set.size() << " images: " << set.description << "\n";
  const PackedSampler sampler(std::move(set), o.data);
  const int step = RunStage1(o, [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); });
  std::cerr << "stage 1 (packed): stopped at step " << step << " in " << o.run_dir << "\n";
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunTrainPacked); }
