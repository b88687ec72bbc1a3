#include "training/trainer.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "training/losses.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

nlohmann::json ReadState(const std::string& state_path) {
  if (!fs::exists(state_path)) return {{"step", 0}};
  std::ifstream in(state_path);
  return nlohmann::json::parse(in);
}

int ReadStep(const std::string& state_path) { return ReadState(state_path).at("step").get<int>(); }

void WriteStep(const std::string& state_path, int step, const nlohmann::json& extra) {
  nlohmann::json j = extra;
  j["step"] = step;
  std::ofstream(state_path + ".tmp") << j.dump(2);
  fs::rename(state_path + ".tmp", state_path);
}

torch::Tensor ToTensor(const cv::Mat& gray) {  // CV_32F [H, W] -> [1, 1, H, W]
  return torch::from_blob(const_cast<float*>(gray.ptr<float>()), {1, 1, gray.rows, gray.cols}, torch::kFloat).clone();
}

// Cells (of `cell` pixels) where B has warped content: [h, w] of 0/1.
torch::Tensor ValidCells(const cv::Mat& valid, int cell) {
  cv::Mat small;
  cv::resize(valid, small, cv::Size(valid.cols / cell, valid.rows / cell), 0, 0, cv::INTER_AREA);
  cv::threshold(small, small, 0.99, 1.0, cv::THRESH_BINARY);
  return ToTensor(small).view({small.rows, small.cols});
}

// DANN's schedule: 0 at the start, ~1 at the end.
// Inverse-frequency class weights, mean 1 over the classes: [K] float.
torch::Tensor DomainBalanceWeights(const std::vector<double>& counts) {
  double total = 0;
  for (double c : counts) total += c;
  std::vector<float> w;
  for (double c : counts) w.push_back(static_cast<float>(total / (counts.size() * c)));
  return torch::tensor(w);
}

double ReversalRamp(double progress) { return 2.0 / (1.0 + std::exp(-10.0 * progress)) - 1.0; }

std::vector<PairSample> SampleBatch(const TrainingSet& data, int n, std::mt19937* rng) {
  std::vector<PairSample> batch;
  for (int i = 0; i < n; ++i) batch.push_back(data.Sample(rng));
  return batch;
}

}  // namespace

double LearningRateAt(int step, int steps, double learning_rate, int decay_start, double final_fraction) {
  if (decay_start <= 0 || step < decay_start) return learning_rate;
  const double t = std::min(1.0, static_cast<double>(step - decay_start) / std::max(1, steps - decay_start));
  return learning_rate * (final_fraction + (1.0 - final_fraction) * 0.5 * (1.0 + std::cos(M_PI * t)));
}


bool Stage1Options::Check() const {
  data.Check();
  if (steps < 1 || batch_pairs < 1 || checkpoint_every < 1) throw std::invalid_argument("Stage1Options: steps, batch_pairs, checkpoint_every must be >= 1");
  if (!(learning_rate > 0)) throw std::invalid_argument("Stage1Options::learning_rate must be > 0");
  if (run_dir.empty()) throw std::invalid_argument("Stage1Options::run_dir is required");
  if (descriptor_loss != "nce" && descriptor_loss != "hinge") {
    throw std::invalid_argument("Stage1Options::descriptor_loss must be nce or hinge, not " + descriptor_loss);
  }
  if (!(nce_temperature > 0)) throw std::invalid_argument("Stage1Options::nce_temperature must be > 0");
  if (domain_steps < 0 || !(domain_learning_rate > 0)) {
    throw std::invalid_argument("Stage1Options: domain_steps must be >= 0 and domain_learning_rate > 0");
  }
  if (lr_decay_start < 0 || lr_decay_start >= steps || !(lr_final_fraction > 0 && lr_final_fraction <= 1)) {
    throw std::invalid_argument("Stage1Options: lr_decay_start must be in [0, steps) and lr_final_fraction in (0, 1]");
  }
  return true;
}

bool NcOptions::Check() const {
  data.Check();
  nc.Check();
  if (features_checkpoint.empty()) throw std::invalid_argument("NcOptions::features_checkpoint is required");
  if (run_dir.empty() || output_model.empty()) throw std::invalid_argument("NcOptions: run_dir and output_model are required");
  if (batch < 2) throw std::invalid_argument("NcOptions::batch must be >= 2 (negatives roll the batch)");
  return true;
}

void TrainStage1(const Stage1Options& o) {
  o.Check();
  at::set_num_threads(o.num_threads);
  const torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);
  fs::create_directories(o.run_dir);
  const std::string model_path = o.run_dir + "/stage1.pt", optim_path = o.run_dir + "/stage1_optimizer.pt",
                    domain_path = o.run_dir + "/domain_classifier.pt", state_path = o.run_dir + "/state.json",
                    log_path = o.run_dir + "/log.csv";
  torch::manual_seed(o.seed);
  ModelArchitecture arch;
  arch.features.stem_channels = o.stem_channels;
  SuperNCNModel model(arch);
  DomainClassifier classifier(256, kNumDomains);
  const nlohmann::json state = ReadState(state_path);
  int step = state.at("step").get<int>();
  if (step > 0 && state.value("descriptor_loss", std::string("hinge")) != o.descriptor_loss) {
    throw std::invalid_argument(state_path + ": the run to resume used descriptor_loss " +
                                state.value("descriptor_loss", std::string("hinge")) + ", not " + o.descriptor_loss);
  }
  if (step > 0) {
    LoadedModel loaded = LoadCheckpoint(model_path);
    if (loaded.model->architecture().features.stem_channels != o.stem_channels) {
      throw std::invalid_argument(model_path + ": resumed run has another stem width");
    }
    model = loaded.model;
    torch::load(classifier, domain_path);
  }
  model->to(device);
  classifier->to(device);
  std::vector<torch::Tensor> params = model->features->parameters();
  for (const auto& p : classifier->parameters()) params.push_back(p);
  torch::optim::Adam optimizer(params, torch::optim::AdamOptions(o.learning_rate));
  if (step > 0 && fs::exists(optim_path)) torch::load(optimizer, optim_path);
  // The adversary's own optimiser for its extra steps (a run that did not have it starts one fresh).
  const std::string domain_optim_path = o.run_dir + "/domain_optimizer.pt";
  torch::optim::Adam domain_optimizer(classifier->parameters(), torch::optim::AdamOptions(o.domain_learning_rate));
  if (step > 0 && fs::exists(domain_optim_path)) torch::load(domain_optimizer, domain_optim_path);

  std::cerr << "stage 1: loading images and teacher keypoints...\n";
  const TrainingSet data(o.data);
  std::cerr << "stage 1: " << data.num_photos() << " photos, " << data.num_webcam_images() << " webcam images, "
            << data.validation_photos().size() << " photos held out; resuming at step " << step << "\n";
  {
    std::ofstream split(o.run_dir + "/validation_photos.txt");
    for (const auto& name : data.validation_photos()) split << name << "\n";
  }
  std::mt19937 rng(o.seed * 7919u + static_cast<unsigned>(step));
  std::vector<double> domain_counts(kNumDomains, 1.0);  // running label counts (Laplace prior) for the balance
  std::ofstream log(log_path, std::ios::app);
  if (step == 0) log << "step,loss,detector,descriptor16,descriptor8,domain,domain_accuracy,reversal,seconds\n";
  model->features->train();
  const int H = o.data.crop_height, W = o.data.crop_width;
  const auto start = std::chrono::steady_clock::now();
  while (step < o.steps) {
    const auto t0 = std::chrono::steady_clock::now();
    const double lr = LearningRateAt(step, o.steps, o.learning_rate, o.lr_decay_start, o.lr_final_fraction);
    for (auto& group : optimizer.param_groups()) static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
    const auto batch = SampleBatch(data, o.batch_pairs, &rng);
    std::vector<torch::Tensor> images, targets, valid8, domains;
    for (const auto& s : batch) {
      images.push_back(ToTensor(s.gray_a));
      targets.push_back(DetectorTargets(s.keypoints_a, H, W));
      valid8.push_back(torch::ones({H / 8, W / 8}));
      domains.push_back(torch::tensor({static_cast<int64_t>(s.domain_a)}));
    }
    for (const auto& s : batch) {
      images.push_back(ToTensor(s.gray_b));
      targets.push_back(DetectorTargets(s.keypoints_b, H, W));
      valid8.push_back(ValidCells(s.valid_b, 8));
      domains.push_back(torch::tensor({static_cast<int64_t>(s.domain_b)}));
    }
    const auto x = torch::cat(images).to(device);  // [2P, 1, H, W]: all A, then all B
    const FeatureNetworkOutput out = model->features->forward(x);
    const auto det = DetectorLoss(out.keypoint_logits, torch::stack(targets).to(device), torch::stack(valid8).to(device));
    torch::Tensor desc16 = torch::zeros({}, x.options()), desc8 = torch::zeros({}, x.options());
    const int P = o.batch_pairs;
    // The hinge variant's 1/8 descriptor: the unit-normalised encoder map (the NCE loss normalises its samples).
    const torch::Tensor fine =
        o.descriptor_loss == "hinge"
            ? torch::nn::functional::normalize(out.features_8, torch::nn::functional::NormalizeFuncOptions().dim(1))
            : torch::Tensor();
    for (int i = 0; i < P; ++i) {
      const auto valid16 = ValidCells(batch[i].valid_b, 16).to(device);
      if (o.descriptor_loss == "nce") {
        desc16 = desc16 + DescriptorNceLoss(out.descriptors[i], out.descriptors[P + i], batch[i].H, 16, valid16,
                                            o.nce_temperature);
        desc8 = desc8 + KeypointNceLoss(out.features_8[i], out.features_8[P + i], batch[i].keypoints_a, batch[i].H,
                                        batch[i].valid_b, o.nce_temperature);
      } else {
        desc16 = desc16 + DescriptorHingeLoss(out.descriptors[i], out.descriptors[P + i], batch[i].H, 16, valid16);
        desc8 = desc8 + DescriptorHingeLoss(fine[i], fine[P + i], batch[i].H, 8, ValidCells(batch[i].valid_b, 8).to(device));
      }
    }
    desc16 = desc16 / P;
    desc8 = desc8 / P;
    torch::Tensor loss = det + desc16 + o.fine_descriptor_weight * desc8;
    double domain_loss = 0, domain_accuracy = 0, reversal = 0;
    auto domain_ce = torch::nn::functional::CrossEntropyFuncOptions();
    const torch::Tensor labels = o.domain_adaptation ? torch::cat(domains).to(device) : torch::Tensor();
    if (o.domain_adaptation && o.balanced_domain_loss) {
      for (const auto& d : domains) domain_counts[d.item<int64_t>()] += 1;
      domain_ce.weight(DomainBalanceWeights(domain_counts).to(device));
    }
    if (o.domain_adaptation) {
      reversal = o.reversal_weight * ReversalRamp(static_cast<double>(step) / o.steps);
      const auto logits = classifier->forward(GradientReversal(out.features_16, reversal));
      const auto ce = torch::nn::functional::cross_entropy(logits, labels, domain_ce);
      loss = loss + ce;
      domain_loss = ce.item<double>();
      domain_accuracy = (logits.argmax(1) == labels).to(torch::kFloat).mean().item<double>();
    }
    optimizer.zero_grad();
    loss.backward();
    torch::nn::utils::clip_grad_norm_(params, 10.0);  // one bad batch must not wreck the run
    optimizer.step();
    if (o.domain_adaptation && o.domain_steps > 0) {
      // The encoder moved: the adversary catches up on the same features, detached, before the next step.
      const auto features = out.features_16.detach();
      for (int k = 0; k < o.domain_steps; ++k) {
        domain_optimizer.zero_grad();
        torch::nn::functional::cross_entropy(classifier->forward(features), labels, domain_ce).backward();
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
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::cerr << "stage 1 step " << step << "/" << o.steps << " loss " << loss.item<double>() << " det "
                << det.item<double>() << " d16 " << desc16.item<double>() << " d8 " << desc8.item<double>()
                << " dom " << domain_loss << " (" << elapsed << " s)\n";
    }
    if (step % o.checkpoint_every == 0 || step == o.steps) {
      SaveCheckpoint(model_path, model, {"stage 1 checkpoint", "", "", "step " + std::to_string(step)}, false);
      torch::save(optimizer, optim_path + ".tmp");
      fs::rename(optim_path + ".tmp", optim_path);
      torch::save(classifier, domain_path + ".tmp");
      fs::rename(domain_path + ".tmp", domain_path);
      torch::save(domain_optimizer, domain_optim_path + ".tmp");
      fs::rename(domain_optim_path + ".tmp", domain_optim_path);
      WriteStep(state_path, step, {{"domain_adaptation", o.domain_adaptation}, {"stem_channels", o.stem_channels},
                                   {"descriptor_loss", o.descriptor_loss}});
    }
  }
}

void TrainNeighbourhoodConsensus(const NcOptions& o) {
  o.Check();
  at::set_num_threads(o.num_threads);
  const torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);
  fs::create_directories(o.run_dir);
  LoadedModel stage1 = LoadCheckpoint(o.features_checkpoint);
  ModelArchitecture arch = stage1.model->architecture();
  arch.nc = o.nc;
  torch::manual_seed(o.seed);
  SuperNCNModel model(arch);
  {
    torch::NoGradGuard no_grad;
    auto src = stage1.model->features->named_parameters();
    for (auto& item : model->features->named_parameters()) item.value().copy_(src[item.key()]);
  }
  model->to(device);
  model->features->eval();
  const std::string nc_path = o.run_dir + "/nc.pt", state_path = o.run_dir + "/nc_state.json";
  int step = ReadStep(state_path);
  if (step > 0) torch::load(model->nc, nc_path);
  torch::optim::Adam optimizer(model->nc->parameters(), torch::optim::AdamOptions(o.learning_rate));

  // Stage 1 is frozen: its descriptors of the positive pairs are computed once.
  std::cerr << "stage 2: loading images and precomputing " << o.num_pairs << " pairs...\n";
  const TrainingSet data(o.data);
  std::mt19937 rng(o.seed);
  std::vector<torch::Tensor> da, db;
  {
    torch::NoGradGuard no_grad;
    for (int i = 0; i < o.num_pairs; ++i) {
      const PairSample s = data.Sample(&rng);
      const auto out = model->features->forward(torch::cat({ToTensor(s.gray_a), ToTensor(s.gray_b)}).to(device));
      da.push_back(out.descriptors[0]);
      db.push_back(out.descriptors[1]);
    }
  }
  const auto all_a = torch::stack(da), all_b = torch::stack(db);  // [N, 256, h, w]
  std::ofstream log(o.run_dir + "/nc_log.csv", std::ios::app);
  if (step == 0) log << "step,loss,score_positive,score_negative,seconds\n";
  std::mt19937 batch_rng(o.seed + static_cast<unsigned>(step));
  const auto start = std::chrono::steady_clock::now();
  while (step < o.steps) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<int64_t> idx(o.batch);
    for (auto& i : idx) i = std::uniform_int_distribution<int64_t>(0, o.num_pairs - 1)(batch_rng);
    const auto index = torch::tensor(idx).to(device);
    const auto a = all_a.index_select(0, index), b = all_b.index_select(0, index);
    const auto positive = MatchScore(ConsensusCorrelation(model->nc, a, b)).mean();
    const auto negative = MatchScore(ConsensusCorrelation(model->nc, a, b.roll(1, 0))).mean();
    const auto loss = negative - positive;
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    ++step;
    log << step << "," << loss.item<double>() << "," << positive.item<double>() << "," << negative.item<double>() << ","
        << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << "\n";
    if (step % 10 == 0) {
      log.flush();
      std::cerr << "stage 2 step " << step << "/" << o.steps << " loss " << loss.item<double>() << " pos "
                << positive.item<double>() << " neg " << negative.item<double>() << " ("
                << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s)\n";
    }
    if (step % o.checkpoint_every == 0 || step == o.steps) {
      torch::save(model->nc, nc_path + ".tmp");
      fs::rename(nc_path + ".tmp", nc_path);
      WriteStep(state_path, step, {});
    }
  }
  ModelProvenance provenance = o.provenance;
  provenance.notes = stage1.provenance.notes + "; stage 2: " + std::to_string(o.steps) + " steps. " + provenance.notes;
  model->to(torch::kCPU);
  SaveCheckpoint(o.output_model, model, provenance, true);
  std::cerr << "wrote " << o.output_model << "\n";
}

}  // namespace superncn
