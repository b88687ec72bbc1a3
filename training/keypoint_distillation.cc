#include "training/keypoint_distillation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "matcher/keypoint_map.h"
#include "matcher/superncn_model.h"
#include "training/dataset.h"
#include "training/tensor_augment.h"
#include "util/logging.h"
#include "util/progress.h"
#include "util/subprocess.h"

namespace superncn {
namespace fs = std::filesystem;

void KeypointDistillationOptions::Check() const {
  data.Check();
  const auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("KeypointDistillationOptions::" + field + " " + why);
  };
  if (teacher_model.empty()) fail("teacher_model", "is required");
  if (output_model.empty()) fail("output_model", "is required");
  if (run_dir.empty()) fail("run_dir", "is required");
  if (teacher_warps < 1) fail("teacher_warps", "must be >= 1 (the target is the adapted map)");
  if (width < 64 || width % 16) fail("width", "must be a multiple of 16, >= 64");
  if (height < 64 || height % 16) fail("height", "must be a multiple of 16, >= 64");
  if (max_images < 0) fail("max_images", "must be >= 0");
  if (degraded_copies < 0) fail("degraded_copies", "must be >= 0");
  if (!(holdout_fraction > 0 && holdout_fraction < 1)) fail("holdout_fraction", "must be in (0, 1)");
  if (steps < 1) fail("steps", "must be >= 1");
  if (batch < 1) fail("batch", "must be >= 1");
  if (!(learning_rate > 0)) fail("learning_rate", "must be > 0");
  if (!(lr_final_fraction > 0 && lr_final_fraction <= 1)) fail("lr_final_fraction", "must be in (0, 1]");
  if (num_threads < 1) fail("num_threads", "must be >= 1");
}

torch::Tensor AdaptedMapCellTargets(const torch::Tensor& adapted_map) {
  CheckShape(adapted_map, {-1, 1, -1, -1}, "AdaptedMapCellTargets map");
  if (adapted_map.size(2) % 8 || adapted_map.size(3) % 8) {
    throw std::invalid_argument("AdaptedMapCellTargets needs a map whose sides are multiples of 8");
  }
  // Depth-to-space's inverse: channel dy * 8 + dx of cell (y, x) is pixel (8y + dy, 8x + dx), as
  // KeypointLogitsToProbability lays them out.
  const torch::Tensor cells = torch::pixel_unshuffle(adapted_map.clamp_min(0), 8);  // [B, 64, h, w]
  const torch::Tensor sum = cells.sum(1, /*keepdim=*/true);
  const torch::Tensor dustbin = (1 - sum).clamp_min(0);
  const torch::Tensor all = torch::cat({cells, dustbin}, 1);
  return all / all.sum(1, /*keepdim=*/true);
}

torch::Tensor SoftCellCrossEntropy(const torch::Tensor& logits, const torch::Tensor& targets) {
  CheckShape(logits, {-1, 65, -1, -1}, "SoftCellCrossEntropy logits");
  if (targets.sizes() != logits.sizes()) throw std::invalid_argument("SoftCellCrossEntropy: targets' shape differs");
  return -(targets * torch::log_softmax(logits, 1)).sum(1).mean();
}

DistillationAgreement MeasureAgreement(const torch::Tensor& logits, const torch::Tensor& targets) {
  torch::NoGradGuard no_grad;
  DistillationAgreement a;
  a.cross_entropy = SoftCellCrossEntropy(logits, targets).item<double>();
  const torch::Tensor strength = std::get<0>(targets.slice(1, 0, 64).max(1)).flatten();
  const torch::Tensor target_at = std::get<1>(targets.slice(1, 0, 64).max(1)).flatten();
  const torch::Tensor student_at = std::get<1>(logits.slice(1, 0, 64).max(1)).flatten();
  const int64_t n = strength.numel();
  const int64_t k = std::max<int64_t>(1, n / 4);
  const torch::Tensor strongest = std::get<1>(strength.topk(k));
  const torch::Tensor t = target_at.index_select(0, strongest), s = student_at.index_select(0, strongest);
  const torch::Tensor dx = (t.remainder(8) - s.remainder(8)).abs(), dy = (t.div(8, "floor") - s.div(8, "floor")).abs();
  a.argmax_within_1px = torch::logical_and(dx <= 1, dy <= 1).to(torch::kDouble).mean().item<double>();
  a.cells = static_cast<int>(k);
  return a;
}

namespace {

// A degraded copy of a [H, W] gray image in [0, 1]: a synthetic night, fog or snow half of the time, else the
// photometric distortion of the stage-1 pairs.
torch::Tensor Degrade(const torch::Tensor& image, std::mt19937* rng) {
  std::uniform_real_distribution<double> u(0, 1);
  if (u(*rng) < 0.5) return PhotometricDistortionGray(image, rng);
  const Domain domains[] = {Domain::kNight, Domain::kNight, Domain::kFog, Domain::kSnow};
  return SyntheticDomainGray(image, domains[std::uniform_int_distribution<int>(0, 3)(*rng)], rng);
}

double CosineRate(const KeypointDistillationOptions& o, int step) {
  const double f = o.lr_final_fraction, t = static_cast<double>(step) / o.steps;
  return o.learning_rate * (f + (1 - f) * 0.5 * (1 + std::cos(M_PI * t)));
}

// Logits of the decoder on rows `rows` of the cache, in chunks (no gradient).
torch::Tensor LogitsOf(FeatureNetwork& net, const torch::Tensor& features, const torch::Tensor& rows) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  for (int64_t i = 0; i < rows.numel(); i += 32) {
    parts.push_back(net->keypoint_logits_of_features_8(
        features.index_select(0, rows.slice(0, i, std::min<int64_t>(i + 32, rows.numel())))));
  }
  return torch::cat(parts);
}

}  // namespace

KeypointDistillationResult DistillKeypointDecoder(const KeypointDistillationOptions& o,
                                                  const std::string& command_line) {
  o.Check();
  at::set_num_threads(o.num_threads);
  torch::manual_seed(o.seed);
  fs::create_directories(o.run_dir);
  LoadedModel teacher = LoadCheckpoint(o.teacher_model);
  FeatureNetwork net = teacher.model->features;
  net->eval();  // BatchNorm by its running statistics throughout: the encoder's, and the decoder's too

  std::vector<TrainingImageEntry> entries = ListTrainingImages(o.data, nullptr);
  if (entries.empty()) throw std::invalid_argument("KeypointDistillationOptions::data has no training images");
  std::mt19937 rng(o.seed);
  std::shuffle(entries.begin(), entries.end(), rng);
  if (o.max_images > 0 && static_cast<int>(entries.size()) > o.max_images) entries.resize(o.max_images);
  const int n = static_cast<int>(entries.size()), copies = 1 + o.degraded_copies;
  const int holdout = std::max(1, static_cast<int>(std::lround(n * o.holdout_fraction)));
  if (holdout >= n) throw std::invalid_argument("KeypointDistillationOptions: too few images to hold some out");
  const int h = o.height / 8, w = o.width / 8;

  // The cache: image i's clean features at row i * copies, its degraded copies after it; its target at row i.
  torch::Tensor features = torch::empty({int64_t{n} * copies, kFineFeatureChannels, h, w});
  torch::Tensor targets = torch::empty({n, 65, h, w});
  {
    torch::NoGradGuard no_grad;
    ProgressLine progress("caching features and adapted maps", n);
    for (int i = 0; i < n; ++i) {
      cv::Mat gray, gray32;
      cv::cvtColor(LoadCentreCrop(entries[i].path, o.width, o.height), gray, cv::COLOR_BGR2GRAY);
      gray.convertTo(gray32, CV_32F, 1.0 / 255);
      const cv::Mat adapted = KeypointProbabilityMap(net, gray32, o.teacher_warps, /*seed=*/0);
      const torch::Tensor map =
          torch::from_blob(const_cast<float*>(adapted.ptr<float>()), {1, 1, o.height, o.width}).clone();
      targets[i] = AdaptedMapCellTargets(map)[0];
      const torch::Tensor image = torch::from_blob(gray32.data, {o.height, o.width}, torch::kFloat).clone();
      for (int c = 0; c < copies; ++c) {
        const torch::Tensor input = c == 0 ? image : Degrade(image, &rng);
        features[int64_t{i} * copies + c] = net->dense_features(input.view({1, 1, o.height, o.width}), 8)[0];
      }
      progress.Update(i + 1);
    }
    progress.Finish();
  }
  // The held-out images' rows: their clean copies, or their degraded ones.
  const auto held_out_rows = [&](bool clean) {
    std::vector<int64_t> rows;
    for (int i = 0; i < holdout; ++i) {
      for (int c = clean ? 0 : 1; c < (clean ? 1 : copies); ++c) rows.push_back(int64_t{i} * copies + c);
    }
    return torch::tensor(rows, torch::kLong);
  };
  const torch::Tensor held_clean = held_out_rows(true), held_degraded = held_out_rows(false);
  const torch::Tensor held_targets = targets.slice(0, 0, holdout);
  const torch::Tensor held_degraded_targets = held_targets.repeat_interleave(o.degraded_copies, 0);
  const auto measure_held_out = [&](DistillationAgreement* clean, DistillationAgreement* degraded) {
    *clean = MeasureAgreement(LogitsOf(net, features, held_clean), held_targets);
    if (o.degraded_copies > 0) {
      *degraded = MeasureAgreement(LogitsOf(net, features, held_degraded), held_degraded_targets);
    }
  };
  KeypointDistillationResult result;
  result.train_images = n - holdout;
  result.holdout_images = holdout;
  measure_held_out(&result.before, &result.before_degraded);

  std::vector<torch::Tensor> parameters;
  for (auto& p : net->named_parameters()) {
    const bool decoder = p.key().rfind("keypoint_decoder.", 0) == 0;
    p.value().set_requires_grad(decoder);
    if (decoder) parameters.push_back(p.value());
  }
  torch::optim::Adam adam(parameters, torch::optim::AdamOptions(o.learning_rate));
  std::ofstream log(fs::path(o.run_dir) / "distill_log.csv");
  log << "step,loss,learning_rate\n";
  const int64_t first_train_row = int64_t{holdout} * copies, train_rows = int64_t{n} * copies - first_train_row;
  double running = 0;
  ProgressLine progress("distilling the keypoint decoder", o.steps);
  for (int step = 0; step < o.steps; ++step) {
    for (auto& group : adam.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).lr(CosineRate(o, step));
    }
    const torch::Tensor rows = torch::randint(train_rows, {o.batch}, torch::kLong) + first_train_row;
    const torch::Tensor loss = SoftCellCrossEntropy(net->keypoint_logits_of_features_8(features.index_select(0, rows)),
                                                    targets.index_select(0, rows.div(copies, "floor")));
    adam.zero_grad();
    loss.backward();
    adam.step();
    running += loss.item<double>();
    if ((step + 1) % 50 == 0) {
      log << step + 1 << "," << running / 50 << "," << CosineRate(o, step) << "\n" << std::flush;
      running = 0;
    }
    progress.Update(step + 1);
  }
  progress.Finish();
  for (auto& p : net->parameters()) p.set_requires_grad(true);
  measure_held_out(&result.after, &result.after_degraded);

  ModelProvenance provenance = teacher.provenance;
  provenance.command = command_line + " (the teacher's own: " + teacher.provenance.command + ")";
  provenance.data = "keypoint decoder distilled on " + std::to_string(result.train_images) +
                    " training images of the teacher's folders; the teacher: " + teacher.provenance.data;
  provenance.commit = GitHeadCommit();
  provenance.notes = "keypoint decoder distilled from the adapted map (" + std::to_string(o.teacher_warps) +
                     " warps) of " + o.teacher_model + " over its frozen encoder, " + std::to_string(o.steps) +
                     " steps; the teacher: " + teacher.provenance.notes;
  SaveCheckpoint(o.output_model, teacher.model, provenance, /*trained=*/true);
  return result;
}

}  // namespace superncn
