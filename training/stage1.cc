#include "training/stage1.h"

#include <chrono>
#include <deque>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "matcher/superncn_model.h"
#include "training/domain.h"
#include "training/losses.h"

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
std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>> SplitInHalves(const std::vector<torch::Tensor>& params) {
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

void Stage1Options::Check() const {
  if (data.crop_width % 16 || data.crop_height % 16 || data.crop_width < 64 || data.crop_height < 64) {
    throw std::invalid_argument("Stage1Options: the crop size must be multiples of 16, >= 64");
  }
  if (steps < 1 || batch_pairs < 1 || checkpoint_every < 1) throw std::invalid_argument("Stage1Options: steps, batch_pairs, checkpoint_every must be >= 1");
  if (!(learning_rate > 0)) throw std::invalid_argument("Stage1Options::learning_rate must be > 0");
  if (!(epipolar_weight >= 0)) throw std::invalid_argument("Stage1Options::epipolar_weight must be >= 0");
  if (!(detector_weight >= 0) || !(descriptor_weight >= 0) || !(fine_descriptor_weight >= 0)) {
    throw std::invalid_argument("Stage1Options: detector_weight, descriptor_weight and fine_descriptor_weight must be >= 0");
  }
  if (run_dir.empty()) throw std::invalid_argument("Stage1Options::run_dir is required");
  if (descriptor_loss != "nce" && descriptor_loss != "hinge") {
    throw std::invalid_argument("Stage1Options::descriptor_loss must be nce or hinge, not " + descriptor_loss);
  }
  if (!(nce_temperature > 0)) throw std::invalid_argument("Stage1Options::nce_temperature must be > 0");
  if (domain_objective != "reversal" && domain_objective != "confusion") {
    throw std::invalid_argument("Stage1Options::domain_objective must be reversal or confusion, not " + domain_objective);
  }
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
    throw std::invalid_argument("Stage1Options::train_keypoint_decoder_only freezes the encoder: it needs "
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
  if (step > 0 && descriptor_loss != o.descriptor_loss) {
    throw std::invalid_argument(state_path + ": the run to resume used descriptor_loss " + descriptor_loss + ", not " +
                                o.descriptor_loss);
  }
  if (step > 0 && state.value("train_keypoint_decoder_only", false) != o.train_keypoint_decoder_only) {
    throw std::invalid_argument(state_path + ": the run to resume " +
                                (o.train_keypoint_decoder_only ? "trained the whole network" : "trained the keypoint decoder alone") +
                                "; its optimiser state cannot continue the other way");
  }
  if (o.train_keypoint_decoder_only && step == 0 && o.init_model.empty()) {
    throw std::invalid_argument(o.run_dir + ": train_keypoint_decoder_only trains the detector of a trained encoder; "
                                "this run has none yet (step 0) and no init_model");
  }
  if (o.freeze_batch_norm && step == 0 && o.init_model.empty()) {
    throw std::invalid_argument(o.run_dir + ": freeze_batch_norm keeps a trained run's BatchNorm statistics; this run "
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

}  // namespace

int RunStage1(const Stage1Options& o, const Stage1Sampler& sampler) {
  o.Check();
  at::set_num_threads(o.num_threads);
  if (o.device == "cuda" && !torch::cuda::is_available()) {
    throw std::runtime_error("Stage1Options::device is cuda, but this libtorch sees no CUDA device");
  }
  const torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);
  const std::string model_path = o.run_dir + "/stage1.pt", legacy_optim_path = o.run_dir + "/stage1_optimizer.pt",
                    adam_a_path = o.run_dir + "/stage1_adam_a.pt", adam_b_path = o.run_dir + "/stage1_adam_b.pt",
                    domain_path = o.run_dir + "/domain_classifier.pt",
                    domain_optim_path = o.run_dir + "/domain_optimizer.pt", state_path = o.run_dir + "/state.json",
                    log_path = o.run_dir + "/log.csv";
  torch::manual_seed(o.seed);
  ModelArchitecture arch;
  arch.features.stem_channels = o.stem_channels;
  arch.features.batch_norm = o.batch_norm;
  SuperNCNModel model(arch);
  DomainClassifier classifier(256, kNumDomains);
  int step = CheckStage1Resume(o);
  fs::create_directories(o.run_dir);
  if (step > 0) {
    model = LoadStage1Model(model_path, "the run to resume", o);
    torch::load(classifier, domain_path);
  } else if (!o.init_model.empty()) {
    model = LoadStage1Model(o.init_model, "init_model", o);
    std::cerr << "stage 1: " << o.run_dir << " starts from the feature network of " << o.init_model << "\n";
  }
  model->to(device);
  classifier->to(device);
  std::vector<torch::Tensor> params;
  if (o.train_keypoint_decoder_only) {
    for (const auto& p : model->features->named_parameters()) {
      if (p.key().rfind("keypoint_decoder.", 0) == 0) params.push_back(p.value());
    }
  } else {
    params = model->features->parameters();
    for (const auto& p : classifier->parameters()) params.push_back(p);
  }
  const auto halves = SplitInHalves(params);
  torch::optim::Adam adam_a(halves.first, torch::optim::AdamOptions(o.learning_rate)),
      adam_b(halves.second, torch::optim::AdamOptions(o.learning_rate));
  if (step > 0 && fs::exists(adam_a_path) && fs::exists(adam_b_path)) {
    torch::load(adam_a, adam_a_path, device);
    torch::load(adam_b, adam_b_path, device);
  } else if (step > 0) {
    std::cerr << "stage 1: " << o.run_dir << " has no split Adam state (" << legacy_optim_path
              << " is from before the split): the Adam moments restart\n";
  }
  // The adversary's own optimiser for its extra steps (a run that did not have it starts one fresh).
  torch::optim::Adam domain_optimizer(classifier->parameters(), torch::optim::AdamOptions(o.domain_learning_rate));
  if (step > 0 && fs::exists(domain_optim_path)) torch::load(domain_optimizer, domain_optim_path, device);

  std::mt19937 rng(o.seed * 7919u + static_cast<unsigned>(step));
  std::vector<double> domain_counts(kNumDomains, 1.0);  // running label counts (Laplace prior) for the balance
  std::deque<std::pair<torch::Tensor, torch::Tensor>> replay;  // recent (features_16, labels), not checkpointed
  std::ofstream log(log_path, std::ios::app);
  if (step == 0) log << "step,loss,detector,descriptor16,descriptor8,domain,domain_accuracy,reversal,seconds\n";
  model->features->train();
  for (const auto& module : model->features->named_modules("", /*include_self=*/false)) {
    // A frozen encoder's statistics stay too: in training mode they would move, and with them the descriptors.
    const bool frozen_encoder = o.train_keypoint_decoder_only && module.key().rfind("encoder.", 0) == 0;
    if (auto* bn = module.value()->as<torch::nn::BatchNorm2d>(); bn && (o.freeze_batch_norm || frozen_encoder)) bn->eval();
  }
  const int H = o.data.crop_height, W = o.data.crop_width, P = o.batch_pairs;
  auto save = [&]() {
    SaveCheckpoint(model_path, model, {"stage 1 checkpoint", "", "", "step " + std::to_string(step)}, false);
    SaveAtomically(adam_a, adam_a_path);
    SaveAtomically(adam_b, adam_b_path);
    SaveAtomically(classifier, domain_path);
    SaveAtomically(domain_optimizer, domain_optim_path);
    WriteRunState(state_path, step, {{"domain_adaptation", o.domain_adaptation}, {"stem_channels", o.stem_channels},
                                     {"batch_norm", o.batch_norm},
                                     {"train_keypoint_decoder_only", o.train_keypoint_decoder_only},
                                     {"descriptor_loss", o.descriptor_loss}, {"domain_objective", o.domain_objective}});
  };
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&start]() { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  double last_save = 0;
  while (step < o.steps) {
    const auto t0 = std::chrono::steady_clock::now();
    const double lr = LearningRateAt(step, o.steps, o.learning_rate, o.lr_decay_start, o.lr_final_fraction);
    for (auto* adam : {&adam_a, &adam_b}) {
      for (auto& group : adam->param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    }
    const Stage1Batch batch = sampler(P, &rng);
    batch.Check(H, W);
    const auto x = batch.images.to(device);
    FeatureNetworkOutput out;
    if (o.train_keypoint_decoder_only) {
      out.keypoint_logits = model->features->keypoint_logits_on_frozen_encoder(x);  // nothing else is trained
    } else {
      out = model->features->forward(x);
    }
    const auto det = DetectorLoss(out.keypoint_logits, batch.detector_targets.to(device), batch.detector_valid.to(device));
    torch::Tensor desc16 = torch::zeros({}, x.options()), desc8 = torch::zeros({}, x.options());
    // The hinge variant's 1/8 descriptor: the unit-normalised encoder map (the NCE loss normalises its samples).
    const torch::Tensor fine =
        o.descriptor_loss == "hinge" && o.fine_descriptor_weight > 0
            ? torch::nn::functional::normalize(out.features_8, torch::nn::functional::NormalizeFuncOptions().dim(1))
            : torch::Tensor();
    const torch::Tensor valid16 = ValidCells(batch.valid_b, 16).to(device);
    // A loss whose weight is 0 is not computed (its column in the log reads 0).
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
                                                                      batch.keypoints_a[i], batch.keypoints_b[i], F,
                                                                      W, H, o.nce_temperature);
        }
        continue;
      }
      if (o.descriptor_loss == "nce") {
        if (coarse) {
          desc16 = desc16 + DescriptorNceLoss(out.descriptors[i], out.descriptors[P + i], Hab, 16, valid16[i],
                                              o.nce_temperature);
        }
        if (fine_loss) {
          desc8 = desc8 + KeypointNceLoss(out.features_8[i], out.features_8[P + i], batch.keypoints_a[i], Hab,
                                          batch.valid_b[i], o.nce_temperature);
        }
      } else {
        if (coarse) desc16 = desc16 + DescriptorHingeLoss(out.descriptors[i], out.descriptors[P + i], Hab, 16, valid16[i]);
        if (fine_loss) {
          desc8 = desc8 + DescriptorHingeLoss(fine[i], fine[P + i], Hab, 8,
                                              ValidCells(batch.valid_b.slice(0, i, i + 1), 8)[0].to(device));
        }
      }
    }
    desc16 = desc16 / P;
    desc8 = desc8 / P;
    torch::Tensor loss = o.detector_weight * det + o.descriptor_weight * desc16 + o.fine_descriptor_weight * desc8;
    double domain_loss = 0, domain_accuracy = 0, reversal = 0;
    auto domain_ce = torch::nn::functional::CrossEntropyFuncOptions();
    const torch::Tensor labels = o.domain_adaptation ? batch.domains.to(device) : torch::Tensor();
    if (o.domain_adaptation && o.balanced_domain_loss) {
      const auto cpu_labels = batch.domains.to(torch::kCPU).contiguous();
      for (int64_t k = 0; k < cpu_labels.numel(); ++k) domain_counts.at(cpu_labels[k].item<int64_t>()) += 1;
      domain_ce.weight(DomainBalanceWeights(domain_counts).to(device));
    }
    if (o.domain_adaptation) {
      reversal = o.reversal_weight * ReversalRamp(static_cast<double>(step) / o.steps);
      // Reversal: the classifier's cross-entropy reaches the encoder reversed. Confusion: the classifier learns the
      // labels on detached features, and the encoder, with the classifier frozen, is pulled towards a uniform output.
      const bool reversed = o.domain_objective == "reversal";
      const torch::Tensor logits = classifier->forward(
          reversed ? GradientReversal(out.features_16, reversal) : out.features_16.detach());
      const torch::Tensor ce = torch::nn::functional::cross_entropy(logits, labels, domain_ce);
      loss = loss + ce;
      if (!reversed) loss = loss + reversal * DomainConfusionLoss(classifier, out.features_16);
      domain_loss = ce.item<double>();
      domain_accuracy = (logits.argmax(1) == labels).to(torch::kFloat).mean().item<double>();
    }
    adam_a.zero_grad();
    adam_b.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(params, 10.0);  // one bad batch must not wreck the run
    adam_a.step();
    adam_b.step();
    if (o.domain_adaptation && o.domain_steps > 0) {
      // The encoder moved: the adversary catches up, on the step's features (detached) or on a draw from the
      // replay buffer of recent ones, before the next step.
      torch::Tensor features = out.features_16.detach(), targets = labels;
      torch::Tensor replay_features, replay_labels;  // the whole buffer, concatenated once per step
      if (o.domain_replay_size > 0) {
        replay.push_back({features, labels});
        int64_t kept = 0;
        for (const auto& r : replay) kept += r.first.size(0);
        while (kept - replay.front().first.size(0) >= o.domain_replay_size) {
          kept -= replay.front().first.size(0);
          replay.pop_front();
        }
        std::vector<torch::Tensor> f, l;
        for (const auto& r : replay) {
          f.push_back(r.first);
          l.push_back(r.second);
        }
        replay_features = torch::cat(f);
        replay_labels = torch::cat(l);
      }
      for (int k = 0; k < o.domain_steps; ++k) {
        if (o.domain_replay_size > 0) {
          const int64_t n = std::min<int64_t>(o.domain_replay_batch, replay_features.size(0));
          const auto pick = torch::randperm(replay_features.size(0), torch::TensorOptions().dtype(torch::kLong))
                                .narrow(0, 0, n)
                                .to(device);
          features = replay_features.index_select(0, pick);
          targets = replay_labels.index_select(0, pick);
        }
        domain_optimizer.zero_grad();
        torch::nn::functional::cross_entropy(classifier->forward(features), targets, domain_ce).backward();
        domain_optimizer.step();
      }
    }
    ++step;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log << step << "," << loss.item<double>() << "," << det.item<double>() << "," << desc16.item<double>() << ","
        << desc8.item<double>() << "," << domain_loss << "," << domain_accuracy << "," << reversal << "," << seconds
        << "\n";
    if (step % 10 == 0) {
      log.flush();
      std::cerr << "stage 1 step " << step << "/" << o.steps << " loss " << loss.item<double>() << " det "
                << det.item<double>() << " d16 " << desc16.item<double>() << " d8 " << desc8.item<double>()
                << " dom " << domain_loss << " (" << elapsed() << " s)\n";
    }
    const bool out_of_time = o.max_seconds > 0 && elapsed() >= o.max_seconds;
    const bool timed_save = o.checkpoint_every_seconds > 0 && elapsed() - last_save >= o.checkpoint_every_seconds;
    if (step % o.checkpoint_every == 0 || step == o.steps || out_of_time || timed_save) {
      save();
      last_save = elapsed();
    }
    if (out_of_time) break;
  }
  log.flush();
  return step;
}

}  // namespace superncn
