#include "training/trainer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <utility>

#include "matcher/sparse_consensus.h"
#include "training/losses.h"
#include "util/logging.h"
#include "util/timer.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

torch::Tensor ToTensor(const cv::Mat& gray) {  // CV_32F [H, W] -> [1, 1, H, W]
  return torch::from_blob(const_cast<float*>(gray.ptr<float>()), {1, 1, gray.rows, gray.cols}, torch::kFloat).clone();
}

std::vector<float> FlatXY(const std::vector<cv::Point2f>& points) {
  std::vector<float> xy;
  for (const auto& p : points) xy.insert(xy.end(), {p.x, p.y});
  return xy;
}

}  // namespace

Stage1Batch ToStage1Batch(const std::vector<PairSample>& samples, int height, int width) {
  std::vector<Stage1Pair> pairs;
  for (const auto& s : samples) {
    if (s.gray_a.rows != height || s.gray_a.cols != width)
      throw std::invalid_argument("ToStage1Batch: a sample is not the crop size");
    Stage1Pair p;
    p.a = ToTensor(s.gray_a).view({height, width});
    p.b = ToTensor(s.gray_b).view({height, width});
    p.valid_b = ToTensor(s.valid_b).view({height, width});
    p.H = s.H;
    p.F = s.F;
    p.keypoints_a = FlatXY(s.keypoints_a);
    p.keypoints_b = FlatXY(s.keypoints_b);
    p.domain_a = s.domain_a;
    p.domain_b = s.domain_b;
    pairs.push_back(std::move(p));
  }
  return MakeStage1Batch(pairs);
}

void NcOptions::Check() const {
  data.Check();
  nc.Check();
  if (features_checkpoint.empty()) throw std::invalid_argument("NcOptions::features_checkpoint is required");
  if (run_dir.empty() || output_model.empty())
    throw std::invalid_argument("NcOptions: run_dir and output_model are required");
  if (batch < 2) throw std::invalid_argument("NcOptions::batch must be >= 2 (negatives roll the batch)");
  if (sparse_neighbours < 1) throw std::invalid_argument("NcOptions::sparse_neighbours must be >= 1");
}

void TrainStage1(const Stage1Options& o) {
  o.Check();
  o.data.Check();
  // A command that cannot resume fails, and one whose run is done returns, before minutes of loading and labelling.
  const int saved_step = CheckStage1Resume(o);
  if (saved_step >= o.steps) {
    Log(LogLevel::kInfo) << "stage 1: " << o.run_dir << " is at step " << saved_step << " of " << o.steps
                         << ": nothing to do\n";
    return;
  }
  at::set_num_threads(o.num_threads);  // a teacher model labels the images with the network
  Log(LogLevel::kInfo) << "stage 1: loading images and teacher keypoints...\n";
  const TrainingSet data(o.data);
  Log(LogLevel::kInfo) << "stage 1: " << data.num_photos() << " photos, " << data.num_webcam_images()
                       << " webcam images, " << data.validation_photos().size() << " photos held out\n";
  fs::create_directories(o.run_dir);
  {
    std::ofstream split(o.run_dir + "/validation_photos.txt");
    for (const auto& name : data.validation_photos()) split << name << "\n";
  }
  RunStage1(o, [&data, &o](int pairs, std::mt19937* rng) {
    std::vector<PairSample> samples;
    for (int i = 0; i < pairs; ++i) samples.push_back(data.Sample(rng));
    return ToStage1Batch(samples, o.data.crop_height, o.data.crop_width);
  });
}

namespace {

// A model for stage 2: stage 1's features (weights and BatchNorm running statistics, so stage 2 reads the
// features exactly as inference will) and a new NC, seeded.
SuperNCNModel StageTwoModel(const LoadedModel& stage1, const NcOptions& o) {
  ModelArchitecture arch = stage1.model->architecture();
  arch.nc = o.nc;
  torch::manual_seed(o.seed);
  SuperNCNModel model(arch);
  torch::NoGradGuard no_grad;
  auto src = stage1.model->features->named_parameters();
  for (auto& item : model->features->named_parameters()) item.value().copy_(src[item.key()]);
  auto src_buffers = stage1.model->features->named_buffers();
  for (auto& item : model->features->named_buffers()) item.value().copy_(src_buffers[item.key()]);
  return model;
}

// Stage 1 is frozen: the descriptors of o.num_pairs positive pairs, computed once. [N, 256, h, w] each.
std::pair<torch::Tensor, torch::Tensor> PositivePairDescriptors(SuperNCNModel& model, const NcOptions& o,
                                                                const torch::Device& device) {
  const TrainingSet data(o.data);
  std::mt19937 rng(o.seed);
  std::vector<torch::Tensor> da, db;
  torch::NoGradGuard no_grad;
  for (int i = 0; i < o.num_pairs; ++i) {
    const PairSample s = data.Sample(&rng);
    const auto out = model->features->forward(torch::cat({ToTensor(s.gray_a), ToTensor(s.gray_b)}).to(device));
    da.push_back(out.descriptors[0]);
    db.push_back(out.descriptors[1]);
  }
  return {torch::stack(da), torch::stack(db)};
}

// The mean NC match score of x[i] against y[i], dense or sparse as o says. x, y: [B, 256, h, w].
torch::Tensor MeanConsensusScore(SuperNCNModel& model, const NcOptions& o, const torch::Tensor& x,
                                 const torch::Tensor& y) {
  if (!o.sparse) return MatchScore(ConsensusCorrelation(model->nc, x, y)).mean();
  SparseConsensusOptions sparse;
  sparse.num_neighbours = o.sparse_neighbours;
  std::vector<torch::Tensor> scores;
  for (int64_t i = 0; i < x.size(0); ++i) {
    const torch::Tensor xi = x.slice(0, i, i + 1), yi = y.slice(0, i, i + 1);
    scores.push_back(SparseMatchScore(SparseConsensus(model->nc, KnnCorrelation(xi, yi, sparse), sparse.block_sites)));
  }
  return torch::stack(scores).mean();
}

}  // namespace

void TrainNeighbourhoodConsensus(const NcOptions& o) {
  o.Check();
  at::set_num_threads(o.num_threads);
  const torch::Device device(o.device == "cuda" ? torch::kCUDA : torch::kCPU);
  fs::create_directories(o.run_dir);
  const LoadedModel stage1 = LoadCheckpoint(o.features_checkpoint);
  SuperNCNModel model = StageTwoModel(stage1, o);
  model->to(device);
  model->features->eval();
  const std::string nc_path = o.run_dir + "/nc.pt", state_path = o.run_dir + "/nc_state.json";
  int step = ReadRunState(state_path).at("step").get<int>();
  if (step > 0) torch::load(model->nc, nc_path);
  torch::optim::Adam optimizer(model->nc->parameters(), torch::optim::AdamOptions(o.learning_rate));

  Log(LogLevel::kInfo) << "stage 2: loading images and precomputing " << o.num_pairs << " pairs...\n";
  const auto [all_a, all_b] = PositivePairDescriptors(model, o, device);
  std::ofstream log(o.run_dir + "/nc_log.csv", std::ios::app);
  if (step == 0) log << "step,loss,score_positive,score_negative,seconds\n";
  std::mt19937 batch_rng(o.seed + static_cast<unsigned>(step));
  const auto start = Clock::now();
  while (step < o.steps) {
    const auto t0 = Clock::now();
    std::vector<int64_t> idx(o.batch);
    for (auto& i : idx) i = std::uniform_int_distribution<int64_t>(0, o.num_pairs - 1)(batch_rng);
    const auto index = torch::tensor(idx).to(device);
    const auto a = all_a.index_select(0, index), b = all_b.index_select(0, index);
    // Weak supervision (NCNet): the same place scores high, a rolled (different) pair low.
    const auto positive = MeanConsensusScore(model, o, a, b);
    const auto negative = MeanConsensusScore(model, o, a, b.roll(1, 0));
    const auto loss = negative - positive;
    optimizer.zero_grad();
    loss.backward();
    optimizer.step();
    ++step;
    log << step << "," << loss.item<double>() << "," << positive.item<double>() << "," << negative.item<double>() << ","
        << SecondsSince(t0) << "\n";
    if (step % 10 == 0) {
      log.flush();
      Log(LogLevel::kInfo) << "stage 2 step " << step << "/" << o.steps << " loss " << loss.item<double>() << " pos "
                           << positive.item<double>() << " neg " << negative.item<double>() << " ("
                           << SecondsSince(start) << " s)\n";
    }
    if (step % o.checkpoint_every == 0 || step == o.steps) {
      torch::save(model->nc, nc_path + ".tmp");
      fs::rename(nc_path + ".tmp", nc_path);
      WriteRunState(state_path, step, {});
    }
  }
  ModelProvenance provenance = o.provenance;
  provenance.notes = stage1.provenance.notes + "; stage 2: " + std::to_string(o.steps) + " steps. " + provenance.notes;
  model->to(torch::kCPU);
  SaveCheckpoint(o.output_model, model, provenance, true);
  Log(LogLevel::kInfo) << "wrote " << o.output_model << "\n";
}

}  // namespace superncn
