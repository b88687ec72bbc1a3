#include "training/stage1.h"

#include <chrono>
#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "matcher/superncn_model.h"
#include "training/losses.h"
#include "util/domain.h"
#include "util/logging.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

// Inverse-frequency class weights, mean 1 over the classes: [K] float.
torch::Tensor DomainBalanceWeights(const std::vector<double>& counts) {
  double total = 0;
  for (double c : counts) total += c;
  std::vector<float> w;
  for (double c : counts) w.push_back(static_cast<float>(total / (counts.size() * c)));
  return torch::tensor(w);
}

// DANN's schedule: 0 at the start, ~1 at the end.
double ReversalRamp(double progress) { return 2.0 / (1.0 + std::exp(-10.0 * progress)) - 1.0; }

// The parameters in two runs of about equal size. Adam works per parameter, so two Adams over the halves are one
// Adam, whose state is saved as two files of half the size.
std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>> SplitInHalves(
    const std::vector<torch::Tensor>& params) {
  int64_t total = 0, seen = 0;
  for (const auto& p : params) total += p.numel();
  std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>> halves;
  for (const auto& p : params) {
    (seen < total / 2 ? halves.first : halves.second).push_back(p);
    seen += p.numel();
  }
  return halves;
}

template <typename T>
void SaveAtomically(const T& object, const std::string& path) {
  torch::save(object, path + ".tmp");
  fs::rename(path + ".tmp", path);
}

}  // namespace

const ChoiceTable<DomainObjective>& DomainObjectiveChoices() {
  static const ChoiceTable<DomainObjective> kChoices = {{"reversal", DomainObjective::kReversal},
                                                        {"confusion", DomainObjective::kConfusion}};
  return kChoices;
}
DomainObjective ParseDomainObjective(const std::string& name) {
  return ParseChoice(DomainObjectiveChoices(), "--domain_objective", name);
}
std::string DomainObjectiveName(DomainObjective objective) {
  return ChoiceName(DomainObjectiveChoices(), "--domain_objective", objective);
}

const ChoiceTable<DescriptorLoss>& DescriptorLossChoices() {
  static const ChoiceTable<DescriptorLoss> kChoices = {{"nce", DescriptorLoss::kNce},
                                                       {"hinge", DescriptorLoss::kHinge}};
  return kChoices;
}
DescriptorLoss ParseDescriptorLoss(const std::string& name) {
  return ParseChoice(DescriptorLossChoices(), "--descriptor_loss", name);
}
std::string DescriptorLossName(DescriptorLoss loss) {
  return ChoiceName(DescriptorLossChoices(), "--descriptor_loss", loss);
}

void Stage1Options::Check() const {
  if (data.crop_width % 16 || data.crop_height % 16 || data.crop_width < 64 || data.crop_height < 64) {
    throw std::invalid_argument("Stage1Options: the crop size must be multiples of 16, >= 64");
  }
  if (steps < 1 || batch_pairs < 1 || checkpoint_every < 1)
    throw std::invalid_argument("Stage1Options: steps, batch_pairs, checkpoint_every must be >= 1");
  if (!(learning_rate > 0)) throw std::invalid_argument("Stage1Options::learning_rate must be > 0");
  if (!(epipolar_weight >= 0)) throw std::invalid_argument("Stage1Options::epipolar_weight must be >= 0");
  if (!(detector_weight >= 0) || !(descriptor_weight >= 0) || !(fine_descriptor_weight >= 0)) {
    throw std::invalid_argument(
        "Stage1Options: detector_weight, descriptor_weight and fine_descriptor_weight must be >= 0");
  }
  if (run_dir.empty()) throw std::invalid_argument("Stage1Options::run_dir is required");
  if (!(nce_temperature > 0)) throw std::invalid_argument("Stage1Options::nce_temperature must be > 0");
  if (domain_steps < 0 || !(domain_learning_rate > 0)) {
    throw std::invalid_argument("Stage1Options: domain_steps must be >= 0 and domain_learning_rate > 0");
  }
  if (lr_decay_start < 0 || lr_decay_start >= steps || !(lr_final_fraction > 0 && lr_final_fraction <= 1)) {
    throw std::invalid_argument("Stage1Options: lr_decay_start must be in [0, steps) and lr_final_fraction in (0, 1]");
  }
  if (domain_replay_size < 0 || domain_replay_batch < 1) {
    throw std::invalid_argument("Stage1Options: domain_replay_size must be >= 0 and domain_replay_batch >= 1");
  }
  if (checkpoint_every_seconds < 0 || max_seconds < 0) {
    throw std::invalid_argument("Stage1Options: checkpoint_every_seconds and max_seconds must be >= 0");
  }
  if (freeze_batch_norm && !batch_norm) {
    throw std::invalid_argument("Stage1Options::freeze_batch_norm needs batch_norm");
  }
  if (train_keypoint_decoder_only && (descriptor_weight > 0 || fine_descriptor_weight > 0 || domain_adaptation)) {
    throw std::invalid_argument(
        "Stage1Options::train_keypoint_decoder_only freezes the encoder: it needs "
        "descriptor_weight 0, fine_descriptor_weight 0 and domain_adaptation off");
  }
  if (device != "cpu" && device != "cuda") throw std::invalid_argument("Stage1Options::device must be cpu or cuda");
}

void Stage1Batch::Check(int H, int W) const {
  const int64_t P = pairs();
  if (P < 1 || static_cast<int64_t>(keypoints_a.size()) != P) {
    throw std::invalid_argument("Stage1Batch: needs >= 1 pair and one keypoint list per pair");
  }
  CheckShape(images, {2 * P, 1, H, W}, "Stage1Batch images");
  CheckShape(detector_targets, {2 * P, H / 8, W / 8}, "Stage1Batch detector_targets");
  CheckShape(detector_valid, {2 * P, H / 8, W / 8}, "Stage1Batch detector_valid");
  CheckShape(valid_b, {P, H, W}, "Stage1Batch valid_b");
  CheckShape(domains, {2 * P}, "Stage1Batch domains");
  if (!fundamentals.empty() && static_cast<int64_t>(fundamentals.size()) != P) {
    throw std::invalid_argument("Stage1Batch: fundamentals must be empty or one per pair");
  }
}

Stage1Batch MakeStage1Batch(const std::vector<Stage1Pair>& pairs) {
  if (pairs.empty()) throw std::invalid_argument("MakeStage1Batch: no pairs");
  const int64_t P = static_cast<int64_t>(pairs.size()), h = pairs[0].a.size(0), w = pairs[0].a.size(1);
  Stage1Batch batch;
  std::vector<torch::Tensor> images, targets, valid_b, domains;
  for (const auto& p : pairs) {
    CheckShape(p.a, {h, w}, "Stage1Pair a");
    images.push_back(p.a.view({1, 1, h, w}));
    targets.push_back(DetectorTargets(p.keypoints_a, h, w));
    domains.push_back(torch::tensor({static_cast<int64_t>(p.domain_a)}));
    batch.homographies.push_back(p.H);
    batch.fundamentals.push_back(p.F);
    batch.keypoints_a.push_back(p.keypoints_a);
    batch.keypoints_b.push_back(p.keypoints_b);
  }
  for (const auto& p : pairs) {
    CheckShape(p.b, {h, w}, "Stage1Pair b");
    CheckShape(p.valid_b, {h, w}, "Stage1Pair valid_b");
    images.push_back(p.b.view({1, 1, h, w}));
    targets.push_back(DetectorTargets(p.keypoints_b, h, w));
    valid_b.push_back(p.valid_b);
    domains.push_back(torch::tensor({static_cast<int64_t>(p.domain_b)}));
  }
  batch.images = torch::cat(images);
  batch.detector_targets = torch::stack(targets);
  batch.valid_b = torch::stack(valid_b);
  batch.detector_valid = torch::cat({torch::ones({P, h / 8, w / 8}), ValidCells(batch.valid_b, 8)});
  batch.domains = torch::cat(domains);
  return batch;
}

torch::Tensor ValidCells(const torch::Tensor& valid, int cell) {
  CheckShape(valid, {-1, -1, -1}, "ValidCells valid");
  // Box average over each cell (what cv::INTER_AREA does for a whole factor), then "entirely valid".
  const auto mean = torch::avg_pool2d(valid.unsqueeze(1).to(torch::kFloat), cell).squeeze(1);
  return (mean > 0.99).to(torch::kFloat);
}

double LearningRateAt(int step, int steps, double learning_rate, int decay_start, double final_fraction) {
  if (decay_start <= 0 || step < decay_start) return learning_rate;
  const double t = std::min(1.0, static_cast<double>(step - decay_start) / std::max(1, steps - decay_start));
  return learning_rate * (final_fraction + (1.0 - final_fraction) * 0.5 * (1.0 + std::cos(M_PI * t)));
}

nlohmann::json ReadRunState(const std::string& state_path) {
  if (!fs::exists(state_path)) return {{"step", 0}};
  std::ifstream in(state_path);
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(state_path + ": not a run state (" + e.what() + ")");
  }
}

void WriteRunState(const std::string& state_path, int step, const nlohmann::json& extra) {
  nlohmann::json j = extra;
  j["step"] = step;
  std::ofstream(state_path + ".tmp") << j.dump(2);
  fs::rename(state_path + ".tmp", state_path);
}

int CheckStage1Resume(const Stage1Options& o) {
  const std::string state_path = o.run_dir + "/state.json";
  const nlohmann::json state = ReadRunState(state_path);
  const int step = state.at("step").get<int>();
  const std::string descriptor_loss = state.value("descriptor_loss", std::string("hinge"));
  if (step > 0 && descriptor_loss != DescriptorLossName(o.descriptor_loss)) {
    throw std::invalid_argument(state_path + ": the run to resume used descriptor_loss " + descriptor_loss + ", not " +
                                DescriptorLossName(o.descriptor_loss));
  }
  if (step > 0 && state.value("train_keypoint_decoder_only", false) != o.train_keypoint_decoder_only) {
    throw std::invalid_argument(
        state_path + ": the run to resume " +
        (o.train_keypoint_decoder_only ? "trained the whole network" : "trained the keypoint decoder alone") +
        "; its optimiser state cannot continue the other way");
  }
  if (o.train_keypoint_decoder_only && step == 0 && o.init_model.empty()) {
    throw std::invalid_argument(o.run_dir +
                                ": train_keypoint_decoder_only trains the detector of a trained encoder; "
                                "this run has none yet (step 0) and no init_model");
  }
  if (o.freeze_batch_norm && step == 0 && o.init_model.empty()) {
    throw std::invalid_argument(o.run_dir +
                                ": freeze_batch_norm keeps a trained run's BatchNorm statistics; this run "
                                "has none yet (step 0) and no init_model");
  }
  return step;
}

namespace {

// The model of `path` (a resumed run's stage1.pt or init_model: `role`), refused unless its architecture is the one
// the options ask for.
SuperNCNModel LoadStage1Model(const std::string& path, const std::string& role, const Stage1Options& o) {
  LoadedModel loaded = LoadCheckpoint(path);
  const FeatureNetworkOptions& found = loaded.model->architecture().features;
  if (found.stem_channels != o.stem_channels || found.batch_norm != o.batch_norm) {
    throw std::invalid_argument(path + ": " + role + " has stem_channels " + std::to_string(found.stem_channels) +
                                " and batch_norm " + (found.batch_norm ? "on" : "off") + "; this run asks for " +
                                std::to_string(o.stem_channels) + " and " + (o.batch_norm ? "on" : "off"));
  }
  return loaded.model;
}

// The files of a run folder.
struct Stage1RunFiles {
  explicit Stage1RunFiles(const std::string& dir)
      : model(dir + "/stage1.pt"),
        legacy_optimizer(dir + "/stage1_optimizer.pt"),
        adam_a(dir + "/stage1_adam_a.pt"),
        adam_b(dir + "/stage1_adam_b.pt"),
        domain_classifier(dir + "/domain_classifier.pt"),
        domain_optimizer(dir + "/domain_optimizer.pt"),
        state(dir + "/state.json"),
        log(dir + "/log.csv") {}
  std::string model, legacy_optimizer, adam_a, adam_b, domain_classifier, domain_optimizer, state, log;
};

// What the optimiser trains: the keypoint decoder alone, or the feature network and the domain classifier.
std::vector<torch::Tensor> TrainedParameters(SuperNCNModel& model, DomainClassifier& classifier,
                                             const Stage1Options& o) {
  std::vector<torch::Tensor> params;
  if (o.train_keypoint_decoder_only) {
    for (const auto& p : model->features->named_parameters()) {
      if (p.key().rfind("keypoint_decoder.", 0) == 0) params.push_back(p.value());
    }
    return params;
  }
  params = model->features->parameters();
  for (const auto& p : classifier->parameters()) params.push_back(p);
  return params;
}

// Training mode, but for the BatchNorm layers the options freeze: all of them (freeze_batch_norm), or a frozen
// encoder's, whose statistics would otherwise move and with them the descriptors.
void SetTrainingModes(SuperNCNModel& model, const Stage1Options& o) {
  model->features->train();
  for (const auto& module : model->features->named_modules("", /*include_self=*/false)) {
    const bool frozen_encoder = o.train_keypoint_decoder_only && module.key().rfind("encoder.", 0) == 0;
    if (auto* bn = module.value()->as<torch::nn::BatchNorm2d>(); bn && (o.freeze_batch_norm || frozen_encoder))
      bn->eval();
  }
}

// The step's descriptor losses at 1/16 (the NC input) and 1/8 (the merge descriptor), averaged over the pairs: the
// epipolar InfoNCE for multi-view pairs, otherwise the options' loss family under the pair's homography. A loss whose
// weight is 0 is not computed (it stays 0).
struct DescriptorLosses {
  torch::Tensor coarse, fine;
};
DescriptorLosses ComputeDescriptorLosses(const FeatureNetworkOutput& out, const Stage1Batch& batch,
                                         const Stage1Options& o, const torch::Device& device) {
  const int P = static_cast<int>(batch.pairs()), H = o.data.crop_height, W = o.data.crop_width;
  const auto options = out.keypoint_logits.options();
  torch::Tensor desc16 = torch::zeros({}, options), desc8 = torch::zeros({}, options);
  // The hinge variant's 1/8 descriptor: the unit-normalised encoder map (the NCE loss normalises its samples).
  const torch::Tensor fine =
      o.descriptor_loss == DescriptorLoss::kHinge && o.fine_descriptor_weight > 0
          ? torch::nn::functional::normalize(out.features_8, torch::nn::functional::NormalizeFuncOptions().dim(1))
          : torch::Tensor();
  const torch::Tensor valid16 = ValidCells(batch.valid_b, 16).to(device);
  const bool coarse = o.descriptor_weight > 0, fine_loss = o.fine_descriptor_weight > 0;
  for (int i = 0; i < P; ++i) {
    const Homography& Hab = batch.homographies[i];
    if (!batch.fundamentals.empty() && batch.fundamentals[i]) {
      const FundamentalMatrix& F = *batch.fundamentals[i];
      if (coarse) {
        desc16 = desc16 + o.epipolar_weight *
                              CellEpipolarNceLoss(out.descriptors[i], out.descriptors[P + i], 16, F, o.nce_temperature);
      }
      if (fine_loss) {
        desc8 = desc8 + o.epipolar_weight * KeypointEpipolarNceLoss(out.features_8[i], out.features_8[P + i],
                                                                    batch.keypoints_a[i], batch.keypoints_b[i], F, W, H,
                                                                    o.nce_temperature);
      }
      continue;
    }
    if (o.descriptor_loss == DescriptorLoss::kNce) {
      if (coarse) {
        desc16 = desc16 +
                 DescriptorNceLoss(out.descriptors[i], out.descriptors[P + i], Hab, 16, valid16[i], o.nce_temperature);
      }
      if (fine_loss) {
        desc8 = desc8 + KeypointNceLoss(out.features_8[i], out.features_8[P + i], batch.keypoints_a[i], Hab,
                                        batch.valid_b[i], o.nce_temperature);
      }
    } else {
      if (coarse)
        desc16 = desc16 + DescriptorHingeLoss(out.descriptors[i], out.descriptors[P + i], Hab, 16, valid16[i]);
      if (fine_loss) {
        desc8 = desc8 + DescriptorHingeLoss(fine[i], fine[P + i], Hab, 8,
                                            ValidCells(batch.valid_b.slice(0, i, i + 1), 8)[0].to(device));
      }
    }
  }
  return {desc16 / P, desc8 / P};
}

// The network and the domain classifier of the run, on `device`: a resumed run's (step > 0), init_model's feature
// network, or fresh ones (seeded by the caller).
void StartOrResumeNetworks(const Stage1Options& o, const Stage1RunFiles& files, int step, const torch::Device& device,
                           SuperNCNModel* model, DomainClassifier* classifier) {
  ModelArchitecture arch;
  arch.features.stem_channels = o.stem_channels;
  arch.features.batch_norm = o.batch_norm;
  *model = SuperNCNModel(arch);
  *classifier = DomainClassifier(256, kNumDomains);
  if (step > 0) {
    *model = LoadStage1Model(files.model, "the run to resume", o);
    torch::load(*classifier, files.domain_classifier);
  } else if (!o.init_model.empty()) {
    *model = LoadStage1Model(o.init_model, "init_model", o);
    Log(LogLevel::kInfo) << "stage 1: " << o.run_dir << " starts from the feature network of " << o.init_model << "\n";
  }
  (*model)->to(device);
  (*classifier)->to(device);
}

// A resumed run's Adam moments; a run from before the split into two files restarts them.
void ResumeAdam(const std::string& run_dir, const Stage1RunFiles& files, const torch::Device& device,
                torch::optim::Adam* adam_a, torch::optim::Adam* adam_b) {
  if (fs::exists(files.adam_a) && fs::exists(files.adam_b)) {
    torch::load(*adam_a, files.adam_a, device);
    torch::load(*adam_b, files.adam_b, device);
  } else {
    Log(LogLevel::kWarning) << "stage 1: " << run_dir << " has no split Adam state (" << files.legacy_optimizer
                            << " is from before the split): the Adam moments restart\n";
  }
}

// The domain classifier's side of stage 1: its terms in the step's loss (the objective, ramped, and the class-balanced
// cross-entropy it learns from), then, after the encoder's update, its extra steps with its own Adam on the step's
// detached features or on a draw from a replay of recent ones (not checkpointed).
class DomainAdversary {
 public:
  DomainAdversary(DomainClassifier classifier, const Stage1Options& o)
      : classifier_(std::move(classifier)),
        o_(o),
        counts_(kNumDomains, 1.0),
        optimizer_(classifier_->parameters(), torch::optim::AdamOptions(o.domain_learning_rate)) {}

  struct Terms {
    torch::Tensor loss;  // added to the step's loss
    double cross_entropy = 0, accuracy = 0, weight = 0;
  };
  // features_16: [2P, 256, h, w], domains: [2P] int64, both on the training device.
  Terms StepLoss(const torch::Tensor& features_16, const torch::Tensor& domains, int step, int steps) {
    labels_ = domains;
    if (o_.balanced_domain_loss) {
      const auto cpu_labels = domains.to(torch::kCPU).contiguous();
      for (int64_t k = 0; k < cpu_labels.numel(); ++k) counts_.at(cpu_labels[k].item<int64_t>()) += 1;
      cross_entropy_.weight(DomainBalanceWeights(counts_).to(domains.device()));
    }
    Terms t;
    t.weight = o_.domain_weight * ReversalRamp(static_cast<double>(step) / steps);
    // Reversal: the classifier's cross-entropy reaches the encoder reversed. Confusion: the classifier learns the
    // labels on detached features, and the encoder, with the classifier frozen, is pulled towards a uniform output.
    const bool reversed = o_.domain_objective == DomainObjective::kReversal;
    const torch::Tensor logits =
        classifier_->forward(reversed ? GradientReversal(features_16, t.weight) : features_16.detach());
    const torch::Tensor ce = torch::nn::functional::cross_entropy(logits, domains, cross_entropy_);
    t.loss = reversed ? ce : ce + t.weight * DomainConfusionLoss(classifier_, features_16);
    t.cross_entropy = ce.item<double>();
    t.accuracy = (logits.argmax(1) == domains).to(torch::kFloat).mean().item<double>();
    return t;
  }

  // The adversary catches up with the encoder that just moved, before the next step.
  void CatchUp(const torch::Tensor& features_16) {
    if (o_.domain_steps == 0) return;
    torch::Tensor features = features_16.detach(), targets = labels_;
    torch::Tensor replay_features, replay_labels;  // the whole buffer, concatenated once per step
    if (o_.domain_replay_size > 0) {
      replay_.push_back({features, labels_});
      int64_t kept = 0;
      for (const auto& r : replay_) kept += r.first.size(0);
      while (kept - replay_.front().first.size(0) >= o_.domain_replay_size) {
        kept -= replay_.front().first.size(0);
        replay_.pop_front();
      }
      std::vector<torch::Tensor> f, l;
      for (const auto& r : replay_) {
        f.push_back(r.first);
        l.push_back(r.second);
      }
      replay_features = torch::cat(f);
      replay_labels = torch::cat(l);
    }
    for (int k = 0; k < o_.domain_steps; ++k) {
      if (o_.domain_replay_size > 0) {
        const int64_t n = std::min<int64_t>(o_.domain_replay_batch, replay_features.size(0));
        const auto pick = torch::randperm(replay_features.size(0), torch::TensorOptions().dtype(torch::kLong))
                              .narrow(0, 0, n)
                              .to(features.device());
        features = replay_features.index_select(0, pick);
        targets = replay_labels.index_select(0, pick);
      }
      optimizer_.zero_grad();
      torch::nn::functional::cross_entropy(classifier_->forward(features), targets, cross_entropy_).backward();
      optimizer_.step();
    }
  }

  void LoadOptimizer(const std::string& path, const torch::Device& device) { torch::load(optimizer_, path, device); }
  void Save(const Stage1RunFiles& files) {
    SaveAtomically(classifier_, files.domain_classifier);
    SaveAtomically(optimizer_, files.domain_optimizer);
  }

 private:
  DomainClassifier classifier_;
  const Stage1Options& o_;
  std::vector<double> counts_;  // running label counts (Laplace prior) for the balance
  torch::optim::Adam optimizer_;
  torch::nn::functional::CrossEntropyFuncOptions cross_entropy_;
  torch::Tensor labels_;                                        // the step's
  std::deque<std::pair<torch::Tensor, torch::Tensor>> replay_;  // recent (features_16, labels)
};

// The model checkpoint and, last, the run state that names its step.
void SaveStage1State(const Stage1Options& o, const Stage1RunFiles& files, SuperNCNModel& model, int step) {
  SaveCheckpoint(files.model, model, {"stage 1 checkpoint", "", "", "step " + std::to_string(step)}, false);
  WriteRunState(files.state, step,
                {{"domain_adaptation", o.domain_adaptation},
                 {"stem_channels", o.stem_channels},
                 {"batch_norm", o.batch_norm},
                 {"train_keypoint_decoder_only", o.train_keypoint_decoder_only},
                 {"descriptor_loss", DescriptorLossName(o.descriptor_loss)},
                 {"domain_objective", DomainObjectiveName(o.domain_objective)}});
}

// One row of the CSV log per step; every 10th step also to stderr (and the log flushed).
void LogStep(int step, int steps, double loss, double detector, const DescriptorLosses& desc,
             const DomainAdversary::Terms& domain, double seconds, double elapsed, std::ofstream* log) {
  *log << step << "," << loss << "," << detector << "," << desc.coarse.item<double>() << "," << desc.fine.item<double>()
       << "," << domain.cross_entropy << "," << domain.accuracy << "," << domain.weight << "," << seconds << "\n";
  if (step % 10 == 0) {
    log->flush();
    Log(LogLevel::kInfo) << "stage 1 step " << step << "/" << steps << " loss " << loss << " det " << detector
                         << " d16 " << desc.coarse.item<double>() << " d8 " << desc.fine.item<double>() << " dom "
                         << domain.cross_entropy << " (" << elapsed << " s)\n";
  }
}

}  // namespace

int RunStage1(const Stage1Options& o, const Stage1Sampler& sampler) {
  o.Check();
  at::set_num_threads(o.num_threads);
  if (o.device == "cuda" && !torch::cuda::is_available()) {
    throw std::runtime_error("Stage1Options::device is cuda, but this libtorch sees no CUDA device");
  }
  const torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);
  const Stage1RunFiles files(o.run_dir);
  torch::manual_seed(o.seed);
  int step = CheckStage1Resume(o);
  fs::create_directories(o.run_dir);
  SuperNCNModel model(nullptr);
  DomainClassifier classifier(nullptr);
  StartOrResumeNetworks(o, files, step, device, &model, &classifier);
  const std::vector<torch::Tensor> params = TrainedParameters(model, classifier, o);
  const auto halves = SplitInHalves(params);
  torch::optim::Adam adam_a(halves.first, torch::optim::AdamOptions(o.learning_rate)),
      adam_b(halves.second, torch::optim::AdamOptions(o.learning_rate));
  if (step > 0) ResumeAdam(o.run_dir, files, device, &adam_a, &adam_b);
  // The adversary's own optimiser for its extra steps (a run that did not have it starts one fresh).
  DomainAdversary adversary(classifier, o);
  if (step > 0 && fs::exists(files.domain_optimizer)) adversary.LoadOptimizer(files.domain_optimizer, device);

  std::mt19937 rng(o.seed * 7919u + static_cast<unsigned>(step));
  std::ofstream log(files.log, std::ios::app);
  // The column "reversal" is the ramped domain weight (either objective); its name is kept for the logs of earlier
  // runs.
  if (step == 0) log << "step,loss,detector,descriptor16,descriptor8,domain,domain_accuracy,reversal,seconds\n";
  SetTrainingModes(model, o);
  const int H = o.data.crop_height, W = o.data.crop_width;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&start]() { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  double last_save = 0;
  while (step < o.steps) {
    const auto t0 = std::chrono::steady_clock::now();
    const double lr = LearningRateAt(step, o.steps, o.learning_rate, o.lr_decay_start, o.lr_final_fraction);
    for (auto* adam : {&adam_a, &adam_b}) {
      for (auto& group : adam->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }
    const Stage1Batch batch = sampler(o.batch_pairs, &rng);
    batch.Check(H, W);
    const auto x = batch.images.to(device);
    FeatureNetworkOutput out;
    if (o.train_keypoint_decoder_only) {
      out.keypoint_logits = model->features->keypoint_logits_on_frozen_encoder(x);  // nothing else is trained
    } else {
      out = model->features->forward(x);
    }
    const auto det =
        DetectorLoss(out.keypoint_logits, batch.detector_targets.to(device), batch.detector_valid.to(device));
    const DescriptorLosses desc = ComputeDescriptorLosses(out, batch, o, device);
    torch::Tensor loss =
        o.detector_weight * det + o.descriptor_weight * desc.coarse + o.fine_descriptor_weight * desc.fine;
    DomainAdversary::Terms domain;
    if (o.domain_adaptation) {
      domain = adversary.StepLoss(out.features_16, batch.domains.to(device), step, o.steps);
      loss = loss + domain.loss;
    }
    adam_a.zero_grad();
    adam_b.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(params, 10.0);  // one bad batch must not wreck the run
    adam_a.step();
    adam_b.step();
    if (o.domain_adaptation) adversary.CatchUp(out.features_16);
    ++step;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    LogStep(step, o.steps, loss.item<double>(), det.item<double>(), desc, domain, seconds, elapsed(), &log);
    const bool out_of_time = o.max_seconds > 0 && elapsed() >= o.max_seconds;
    const bool timed_save = o.checkpoint_every_seconds > 0 && elapsed() - last_save >= o.checkpoint_every_seconds;
    if (step % o.checkpoint_every == 0 || step == o.steps || out_of_time || timed_save) {
      SaveAtomically(adam_a, files.adam_a);
      SaveAtomically(adam_b, files.adam_b);
      adversary.Save(files);
      SaveStage1State(o, files, model, step);
      last_save = elapsed();
    }
    if (out_of_time) break;
  }
  log.flush();
  return step;
}

}  // namespace superncn
