// superncn_train: the project's trainer. Sub-commands `features` (stage 1), `nc` (stage 2), `probe` (the
// frozen-feature domain probe of the ablation), `pack` (the training set for the libtorch-only GPU trainer) and
// `distill` (the keypoint decoder learns the adapted map in one pass).
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "training/domain_probe.h"
#include "training/keypoint_distillation.h"
#include "training/stage1_flags.h"
#include "training/trainer.h"
#include "util/command_main.h"
#include "util/logging_flags.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

// The image folders and crops every subcommand reads.
void AddDatasetFlags(CLI::App* sub, DatasetOptions* data) {
  sub->add_option("--photo_dirs", data->photo_dirs, "Folders of photos (self-supervised pairs)");
  sub->add_option("--webcam_dirs", data->webcam_dirs, "Folders of static-camera captures (one camera each)");
  sub->add_option("--multiview_dirs", data->multiview_dirs,
                  "Scenes with ground-truth cameras (strecha layout: images/, cameras/): epipolar supervision");
  sub->add_option("--multiview_probability", data->multiview_probability, "Share of multi-view pairs")
      ->capture_default_str();
  sub->add_option("--multiview_max_gap", data->multiview_max_gap, "Views at most this far apart form a pair")
      ->capture_default_str();
  sub->add_option("--validation_fraction", data->validation_fraction, "Photos held out")->capture_default_str();
  sub->add_option("--split_seed", data->split_seed, "Seed of the held-out draw")->capture_default_str();
  sub->add_option("--crop_width", data->crop_width)->capture_default_str();
  sub->add_option("--crop_height", data->crop_height)->capture_default_str();
}

// The keypoint labels of stage 1 and of the pack (not of the NC stage, which reads only the image pairs).
void AddTeacherFlags(CLI::App* sub, DatasetOptions* data) {
  sub->add_option("--teacher_model", data->teacher_model,
                  "Label keypoints with this model's adapted keypoint map instead of Shi-Tomasi");
  sub->add_option("--teacher_warps", data->adaptation_warps, "Homographies of the teacher's adaptation")
      ->capture_default_str();
}

// `superncn_train pack`: the training images packed for superncn_train_packed.
struct PackCommand {
  std::string output;                                  // the packed set (.pt)
  int width = 288, height = 216, max_keypoints = 150;  // packed image size, teacher keypoints per image
  int num_threads = 2;                                 // libtorch threads (a teacher model's passes)
};

void AddPackFlags(CLI::App* sub, PackCommand* pack) {
  sub->add_option("--output", pack->output, "The packed set (.pt)")->required();
  sub->add_option("--width", pack->width, "Packed image width")->capture_default_str();
  sub->add_option("--height", pack->height, "Packed image height")->capture_default_str();
  sub->add_option("--max_keypoints", pack->max_keypoints, "Teacher keypoints per packed image")->capture_default_str();
  sub->add_option("--num_threads", pack->num_threads, "libtorch threads (a teacher model's passes)")
      ->capture_default_str();
}

void AddNcFlags(CLI::App* sub, NcOptions* nc) {
  sub->add_option("--features_checkpoint", nc->features_checkpoint, "stage1.pt of a stage-1 run")->required();
  sub->add_option("--run_dir", nc->run_dir)->required();
  sub->add_option("--output_model", nc->output_model, "The final model file")->required();
  sub->add_option("--num_pairs", nc->num_pairs)->capture_default_str();
  sub->add_option("--steps", nc->steps)->capture_default_str();
  sub->add_option("--batch", nc->batch)->capture_default_str();
  sub->add_option("--learning_rate", nc->learning_rate)->capture_default_str();
  sub->add_option("--num_threads", nc->num_threads)->capture_default_str();
  sub->add_option("--seed", nc->seed)->capture_default_str();
  sub->add_option("--device", nc->device)->capture_default_str();
  sub->add_option("--sparse", nc->sparse, "1: train NC on the k-NN sites, as the matcher's sparse path runs it")
      ->capture_default_str();
  sub->add_option("--sparse_neighbours", nc->sparse_neighbours)->capture_default_str();
  sub->add_option("--notes", nc->provenance.notes, "Free text recorded in the model (hardware, wall time)");
}

void AddProbeFlags(CLI::App* sub, DomainProbeOptions* probe) {
  sub->add_option("--model", probe->model_path, "SuperNCN checkpoint")->required();
  sub->add_option("--photo_dirs", probe->photo_dirs, "Photos (train split trains, held-out split tests)");
  sub->add_option("--train_webcam_dirs", probe->train_webcam_dirs, "Static cameras that train the probe");
  sub->add_option("--test_webcam_dirs", probe->test_webcam_dirs, "Static cameras that test it");
  sub->add_option("--max_train_photos", probe->max_train_photos)->capture_default_str();
  sub->add_option("--epochs", probe->epochs)->capture_default_str();
  sub->add_option("--num_threads", probe->num_threads)->capture_default_str();
  sub->add_option("--seed", probe->seed)->capture_default_str();
}

void AddDistillFlags(CLI::App* sub, KeypointDistillationOptions* d) {
  sub->add_option("--teacher_model", d->teacher_model, "The model whose adapted keypoint map the decoder learns")
      ->required();
  sub->add_option("--output_model", d->output_model, "The model written: the teacher with the decoder distilled")
      ->required();
  sub->add_option("--run_dir", d->run_dir, "Folder of the log")->required();
  sub->add_option_function<std::string>(
         "--student", [d](const std::string& name) { d->student = ParseDistillationStudent(name); },
         "What trains: decoder (the keypoint decoder over the frozen encoder) or conv3 (a keypoint branch: the conv3 "
         "block and the decoder over the frozen conv1-conv2 blocks)")
      ->default_str("decoder");
  sub->add_option("--student_init", d->student_init,
                  "With --student conv3: a model with a keypoint branch whose branch goes on training");
  sub->add_option("--teacher_warps", d->teacher_warps, "Warps of the teacher's adaptation")->capture_default_str();
  sub->add_option("--width", d->width, "Crop width (multiple of 16)")->capture_default_str();
  sub->add_option("--height", d->height, "Crop height (multiple of 16)")->capture_default_str();
  sub->add_option("--max_images", d->max_images, "Images used (0: all)")->capture_default_str();
  sub->add_option("--degraded_copies", d->degraded_copies, "Degraded copies of each image that learn its target")
      ->capture_default_str();
  sub->add_option("--warped_copies", d->warped_copies,
                  "Warped copies of each image that learn its target warped the same way")
      ->capture_default_str();
  sub->add_option("--webcam_mean_weight", d->webcam_mean_weight,
                  "Share of a webcam image's target that is its folder's mean adapted map (0: its own)")
      ->capture_default_str();
  sub->add_option("--holdout_fraction", d->holdout_fraction, "Images held out to measure the agreement")
      ->capture_default_str();
  sub->add_option("--steps", d->steps)->capture_default_str();
  sub->add_option("--batch", d->batch)->capture_default_str();
  sub->add_option("--learning_rate", d->learning_rate)->capture_default_str();
  sub->add_option("--lr_final_fraction", d->lr_final_fraction)->capture_default_str();
  sub->add_option("--num_threads", d->num_threads)->capture_default_str();
  sub->add_option("--seed", d->seed)->capture_default_str();
}

void PrintAgreement(const char* what, const DistillationAgreement& a) {
  std::cout << "  " << what << ": argmax within 1 px " << a.argmax_within_1px << " of " << a.cells
            << " strongest cells, cross-entropy " << a.cross_entropy << "\n";
}

void RunDistill(KeypointDistillationOptions d, const DatasetOptions& data, const std::string& command_line) {
  d.data = data;
  const KeypointDistillationResult r = DistillKeypointDecoder(d, command_line);
  std::cout << "distilled the keypoint decoder of " << d.teacher_model << " on " << r.train_images << " images into "
            << d.output_model << "; held out " << r.holdout_images << ":\n";
  PrintAgreement("clean, before", r.before);
  PrintAgreement("clean, after", r.after);
  if (d.degraded_copies > 0) {
    PrintAgreement("degraded, before", r.before_degraded);
    PrintAgreement("degraded, after", r.after_degraded);
  }
  if (d.warped_copies > 0) {
    PrintAgreement("warped, before", r.before_warped);
    PrintAgreement("warped, after", r.after_warped);
  }
}

void RunProbe(const DomainProbeOptions& probe) {
  const DomainProbeResult r = RunDomainProbe(probe);
  std::cout << "domain probe of " << probe.model_path << ": train " << r.num_train << " images, accuracy "
            << r.train_accuracy << "; test " << r.num_test << " images, accuracy " << r.test_accuracy
            << " (chance = most frequent test label: " << r.chance << "; test images per domain";
  for (size_t d = 0; d < r.test_counts.size(); ++d) {
    std::cout << " " << DomainName(static_cast<Domain>(d)) << " " << r.test_counts[d];
  }
  std::cout << ")\n";
}

void RunPack(const PackCommand& pack, const DatasetOptions& data) {
  at::set_num_threads(pack.num_threads);
  const PackedTrainingSet set = PackTrainingSet(data, pack.width, pack.height, pack.max_keypoints);
  SavePackedTrainingSet(set, pack.output);
  std::cout << "packed " << set.size() << " images into " << pack.output << ": " << set.description << "\n";
}

// Stage 2, with the provenance the model records: the command line, the data folders and the commit.
void RunNc(NcOptions nc, const DatasetOptions& data, const std::string& command_line) {
  nc.data = data;
  nc.provenance.command = command_line;
  std::string folders;
  for (const auto& d : data.photo_dirs) folders += "photos:" + d + " ";
  for (const auto& d : data.webcam_dirs) folders += "webcam:" + d + " ";
  for (const auto& d : data.multiview_dirs) folders += "multiview:" + d + " ";
  nc.provenance.data = folders;
  nc.provenance.commit = GitHeadCommit();
  TrainNeighbourhoodConsensus(nc);
}

}  // namespace

int RunTrainCommand(int argc, char** argv) {
  std::string command_line;
  for (int i = 0; i < argc; ++i) command_line += (i ? " " : "") + std::string(argv[i]);
  CLI::App app{"Train SuperNCN: stage 1 (features) and stage 2 (nc)."};
  app.require_subcommand(1);
  app.fallthrough();  // --log_level / --quiet after the subcommand too
  AddLogLevelFlags(&app);
  DatasetOptions data;
  Stage1Options s1;
  CLI::App* features = app.add_subcommand("features", "Stage 1: detector + descriptor with domain adaptation");
  AddDatasetFlags(features, &data);
  AddStage1Flags(features, &s1);
  AddTeacherFlags(features, &data);
  PackCommand pack;
  CLI::App* pack_cmd = app.add_subcommand("pack", "Pack the training images for superncn_train_packed (libtorch only)");
  AddDatasetFlags(pack_cmd, &data);
  AddPackFlags(pack_cmd, &pack);
  AddTeacherFlags(pack_cmd, &data);
  NcOptions nc;
  CLI::App* nc_cmd = app.add_subcommand("nc", "Stage 2: neighbourhood consensus on frozen stage-1 descriptors");
  AddDatasetFlags(nc_cmd, &data);
  AddNcFlags(nc_cmd, &nc);
  DomainProbeOptions probe;
  CLI::App* probe_cmd =
      app.add_subcommand("probe", "Domain probe: a fresh domain classifier on frozen encoder features");
  AddProbeFlags(probe_cmd, &probe);
  KeypointDistillationOptions distill;
  CLI::App* distill_cmd = app.add_subcommand(
      "distill", "The keypoint decoder learns the model's adapted map in one pass, over its frozen encoder");
  AddDatasetFlags(distill_cmd, &data);
  AddDistillFlags(distill_cmd, &distill);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (probe_cmd->parsed()) {
    RunProbe(probe);
  } else if (distill_cmd->parsed()) {
    RunDistill(distill, data, command_line);
  } else if (pack_cmd->parsed()) {
    RunPack(pack, data);
  } else if (features->parsed()) {
    s1.data = data;
    TrainStage1(s1);
  } else {
    RunNc(nc, data, command_line);
  }
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunTrainCommand); }
