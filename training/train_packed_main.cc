// superncn_train_packed: stage 1 on a packed training set (superncn_train pack) with libtorch alone, for GPU machines
// without OpenCV. The same Stage1Options, loop and flags (training/stage1_flags.h) as `superncn_train features`.
// Usage: superncn_train_packed --pack set.pt --run_dir DIR [--steps N] [--max_seconds S] [--device cuda] ...
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <string>

#include "training/packed_set.h"
#include "training/stage1_flags.h"
#include "util/command_main.h"
#include "util/logging_flags.h"

namespace superncn {

int RunTrainPacked(int argc, char** argv) {
  Stage1Options o;
  std::string pack_path;
  CLI::App app{"Stage 1 on a packed training set (superncn_train pack), libtorch alone."};
  app.add_option("--pack", pack_path, "Packed training set (superncn_train pack)")->required();
  AddStage1Flags(&app, &o);
  AddLogLevelFlags(&app);
  app.add_option("--crop_width", o.data.crop_width)->capture_default_str();
  app.add_option("--crop_height", o.data.crop_height)->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  PackedTrainingSet set = LoadPackedTrainingSet(pack_path);
  Log(LogLevel::kInfo) << "stage 1 (packed): " << set.size() << " images: " << set.description << "\n";
  const PackedSampler sampler(std::move(set), o.data);
  const int step = RunStage1(o, [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); });
  Log(LogLevel::kInfo) << "stage 1 (packed): stopped at step " << step << " in " << o.run_dir << "\n";
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunTrainPacked); }
