// superncn_train: the project's trainer. Sub-commands `features` (stage 1), `nc` (stage 2), `probe` (the
// frozen-feature domain probe of the ablation) and `pack` (the training set for the libtorch-only GPU trainer).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "training/domain_probe.h"
#include "training/stage1_flags.h"
#include "training/trainer.h"
#include "util/command_main.h"
#include "util/subprocess.h"

namespace superncn {

int RunTrainCommand(int argc, char** argv) {
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);
  CLI::App app{"Train SuperNCN: stage 1 (features) and stage 2 (nc)."};
  app.require_subcommand(1);
  DatasetOptions data;
  auto add_data = [&data](CLI::App* sub) {
    sub->add_option("--photo_dirs", data.photo_dirs, "Folders of photos (self-supervised pairs)");
    sub->add_option("--webcam_dirs", data.webcam_dirs, "Folders of static-camera captures (one camera each)");
    sub->add_option("--multiview_dirs", data.multiview_dirs,
                    "Scenes with ground-truth cameras (strecha layout: images/, cameras/): epipolar supervision");
    sub->add_option("--multiview_probability", data.multiview_probability, "Share of multi-view pairs")
        ->capture_default_str();
    sub->add_option("--multiview_max_gap", data.multiview_max_gap, "Views at most this far apart form a pair")
        ->capture_default_str();
    sub->add_option("--validation_fraction", data.validation_fraction, "Photos held out")->capture_default_str();
    sub->add_option("--split_seed", data.split_seed, "Seed of the held-out draw")->capture_default_str();
    sub->add_option("--crop_width", data.crop_width)->capture_default_str();
    sub->add_option("--crop_height", data.crop_height)->capture_default_str();
  };
  Stage1Options s1;
  CLI::App* features = app.add_subcommand("features", "Stage 1: detector + descriptor with domain adaptation");
  add_data(features);
  AddStage1Flags(features, &s1);

  std::string pack_output;
  int pack_width = 288, pack_height = 216, pack_keypoints = 150;
  CLI::App* pack_cmd = app.add_subcommand("pack", "Pack the training images for superncn_train_packed (libtorch only)");
  add_data(pack_cmd);
  pack_cmd->add_option("--output", pack_output, "The packed set (.pt)")->required();
  pack_cmd->add_option("--width", pack_width, "Packed image width")->capture_default_str();
  pack_cmd->add_option("--height", pack_height, "Packed image height")->capture_default_str();
  pack_cmd->add_option("--max_keypoints", pack_keypoints, "Teacher keypoints per packed image")->capture_default_str();
  int pack_threads = 2;
  pack_cmd->add_option("--num_threads", pack_threads, "libtorch threads (a teacher model's passes)")->capture_default_str();
  // The keypoint labels of stage 1 and of the pack (not of the NC stage, which reads only the image pairs).
  for (CLI::App* sub : {features, pack_cmd}) {
    sub->add_option("--teacher_model", data.teacher_model,
                    "Label keypoints with this model's adapted keypoint map instead of Shi-Tomasi");
    sub->add_option("--teacher_warps", data.adaptation_warps, "Homographies of the teacher's adaptation")
        ->capture_default_str();
  }
  NcOptions nc;
  CLI::App* nc_cmd = app.add_subcommand("nc", "Stage 2: neighbourhood consensus on frozen stage-1 descriptors");
  add_data(nc_cmd);
  nc_cmd->add_option("--features_checkpoint", nc.features_checkpoint, "stage1.pt of a stage-1 run")->required();
  nc_cmd->add_option("--run_dir", nc.run_dir)->required();
  nc_cmd->add_option("--output_model", nc.output_model, "The final model file")->required();
  nc_cmd->add_option("--num_pairs", nc.num_pairs)->capture_default_str();
  nc_cmd->add_option("--steps", nc.steps)->capture_default_str();
  nc_cmd->add_option("--batch", nc.batch)->capture_default_str();
  nc_cmd->add_option("--learning_rate", nc.learning_rate)->capture_default_str();
  nc_cmd->add_option("--num_threads", nc.num_threads)->capture_default_str();
  nc_cmd->add_option("--seed", nc.seed)->capture_default_str();
  nc_cmd->add_option("--device", nc.device)->capture_default_str();
  nc_cmd->add_option("--sparse", nc.sparse, "1: train NC on the k-NN sites, as the matcher's sparse path runs it")
      ->capture_default_str();
  nc_cmd->add_option("--sparse_neighbours", nc.sparse_neighbours)->capture_default_str();
  nc_cmd->add_option("--notes", nc.provenance.notes, "Free text recorded in the model (hardware, wall time)");
  DomainProbeOptions probe;
  CLI::App* probe_cmd = app.add_subcommand("probe", "Domain probe: a fresh domain classifier on frozen encoder features");
  probe_cmd->add_option("--model", probe.model_path, "SuperNCN checkpoint")->required();
  probe_cmd->add_option("--photo_dirs", probe.photo_dirs, "Photos (train split trains, held-out split tests)");
  probe_cmd->add_option("--train_webcam_dirs", probe.train_webcam_dirs, "Static cameras that train the probe");
  probe_cmd->add_option("--test_webcam_dirs", probe.test_webcam_dirs, "Static cameras that test it");
  probe_cmd->add_option("--max_train_photos", probe.max_train_photos)->capture_default_str();
  probe_cmd->add_option("--epochs", probe.epochs)->capture_default_str();
  probe_cmd->add_option("--num_threads", probe.num_threads)->capture_default_str();
  probe_cmd->add_option("--seed", probe.seed)->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (probe_cmd->parsed()) {
    const DomainProbeResult r = RunDomainProbe(probe);
    std::cout << "domain probe of " << probe.model_path << ": train " << r.num_train << " images, accuracy "
              << r.train_accuracy << "; test " << r.num_test << " images, accuracy " << r.test_accuracy
              << " (chance = most frequent test label: " << r.chance << "; test images per domain";
    for (size_t d = 0; d < r.test_counts.size(); ++d) {
      std::cout << " " << DomainName(static_cast<Domain>(d)) << " " << r.test_counts[d];
    }
    std::cout << ")\n";
  } else if (pack_cmd->parsed()) {
    at::set_num_threads(pack_threads);
    const PackedTrainingSet set = PackTrainingSet(data, pack_width, pack_height, pack_keypoints);
    SavePackedTrainingSet(set, pack_output);
    std::cout << "packed " << set.size() << " images into " << pack_output << ": " << set.description << "\n";
  } else if (features->parsed()) {
    s1.data = data;
    TrainStage1(s1);
  } else {
    nc.data = data;
    nc.provenance.command = command_line;
    std::string folders;
    for (const auto& d : data.photo_dirs) folders += "photos:" + d + " ";
    for (const auto& d : data.webcam_dirs) folders += "webcam:" + d + " ";
    for (const auto& d : data.multiview_dirs) folders += "multiview:" + d + " ";
    nc.provenance.data = folders;
    const ProcessResult git = RunProcess({"git", "rev-parse", "HEAD"});
    nc.provenance.commit = git.exit_code == 0 ? git.output.substr(0, 40) : "unknown";
    TrainNeighbourhoodConsensus(nc);
  }
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunTrainCommand); }
