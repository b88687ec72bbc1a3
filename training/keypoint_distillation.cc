#include "training/keypoint_distillation.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "matcher/keypoint_map.h"
#include "matcher/superncn_model.h"
#include "training/dataset.h"
#include "training/tensor_augment.h"
#include "util/homography.h"
#include "util/logging.h"
#include "util/progress.h"
#include "util/subprocess.h"

namespace superncn {
namespace fs = std::filesystem;

DistillationStudent ParseDistillationStudent(const std::string& name) {
  static const ChoiceTable<DistillationStudent> kChoices = {{"decoder", DistillationStudent::kDecoder},
                                                            {"conv3", DistillationStudent::kConv3}};
  return ParseChoice(kChoices, "distillation student", name);
}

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
  if (warped_copies < 0) fail("warped_copies", "must be >= 0");
  if (!(webcam_mean_weight >= 0 && webcam_mean_weight <= 1)) fail("webcam_mean_weight", "must be in [0, 1]");
  if (!student_init.empty() && student != DistillationStudent::kConv3) fail("student_init", "needs student conv3");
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

namespace {

void CheckValidCells(const torch::Tensor& valid, const torch::Tensor& logits, const char* what) {
  if (!valid.defined()) return;
  CheckShape(valid, {logits.size(0), 1, logits.size(2), logits.size(3)}, what);
}

}  // namespace

torch::Tensor SoftCellCrossEntropy(const torch::Tensor& logits, const torch::Tensor& targets,
                                   const torch::Tensor& valid) {
  CheckShape(logits, {-1, 65, -1, -1}, "SoftCellCrossEntropy logits");
  if (targets.sizes() != logits.sizes()) throw std::invalid_argument("SoftCellCrossEntropy: targets' shape differs");
  CheckValidCells(valid, logits, "SoftCellCrossEntropy valid");
  const torch::Tensor per_cell = -(targets * torch::log_softmax(logits, 1)).sum(1, /*keepdim=*/true);
  if (!valid.defined()) return per_cell.mean();
  return (per_cell * valid).sum() / valid.sum().clamp_min(1);
}

DistillationAgreement MeasureAgreement(const torch::Tensor& logits, const torch::Tensor& targets,
                                       const torch::Tensor& valid) {
  torch::NoGradGuard no_grad;
  CheckValidCells(valid, logits, "MeasureAgreement valid");
  DistillationAgreement a;
  a.cross_entropy = SoftCellCrossEntropy(logits, targets, valid).item<double>();
  torch::Tensor strength = std::get<0>(targets.slice(1, 0, 64).max(1)).flatten();
  const torch::Tensor target_at = std::get<1>(targets.slice(1, 0, 64).max(1)).flatten();
  const torch::Tensor student_at = std::get<1>(logits.slice(1, 0, 64).max(1)).flatten();
  int64_t n = strength.numel();
  if (valid.defined()) {
    const torch::Tensor counts = valid.flatten() > 0.5;
    n = counts.sum().item<int64_t>();
    strength = torch::where(counts, strength, torch::full_like(strength, -1));  // below every valid cell's
  }
  const int64_t k = std::max<int64_t>(1, n / 4);
  const torch::Tensor strongest = std::get<1>(strength.topk(k));
  const torch::Tensor t = target_at.index_select(0, strongest), s = student_at.index_select(0, strongest);
  const torch::Tensor dx = (t.remainder(8) - s.remainder(8)).abs(), dy = (t.div(8, "floor") - s.div(8, "floor")).abs();
  a.argmax_within_1px = torch::logical_and(dx <= 1, dy <= 1).to(torch::kDouble).mean().item<double>();
  a.cells = static_cast<int>(k);
  return a;
}

std::vector<cv::Mat> BlendWithCameraMeans(const std::vector<cv::Mat>& maps, const std::vector<int>& cameras,
                                          const std::vector<bool>& counts, double weight) {
  if (cameras.size() != maps.size() || counts.size() != maps.size()) {
    throw std::invalid_argument("BlendWithCameraMeans needs a camera and a count flag per map");
  }
  if (!(weight >= 0 && weight <= 1)) throw std::invalid_argument("BlendWithCameraMeans needs a weight in [0, 1]");
  for (const cv::Mat& m : maps) {
    if (m.type() != CV_32F || m.size() != maps.front().size()) {
      throw std::invalid_argument("BlendWithCameraMeans needs CV_32F maps of one size");
    }
  }
  std::map<int, std::pair<cv::Mat, int>> sums;  // camera -> (sum of its counted maps, how many)
  for (size_t i = 0; i < maps.size(); ++i) {
    if (cameras[i] < 0 || !counts[i]) continue;
    auto& [sum, how_many] = sums[cameras[i]];
    if (sum.empty()) sum = cv::Mat::zeros(maps[i].size(), CV_32F);
    sum += maps[i];
    ++how_many;
  }
  std::vector<cv::Mat> blended(maps.size());
  for (size_t i = 0; i < maps.size(); ++i) {
    const auto found = cameras[i] < 0 ? sums.end() : sums.find(cameras[i]);
    if (found == sums.end()) {
      blended[i] = maps[i].clone();
      continue;
    }
    const auto& [sum, how_many] = found->second;
    cv::addWeighted(sum, weight / how_many, maps[i], 1 - weight, 0, blended[i]);
  }
  return blended;
}

torch::Tensor WarpedValidCells(const cv::Matx33d& H, int width, int height, int margin) {
  if (width % 8 || height % 8 || width < 8 || height < 8) {
    throw std::invalid_argument("WarpedValidCells needs sides that are positive multiples of 8");
  }
  if (margin < 0) throw std::invalid_argument("WarpedValidCells needs a margin >= 0");
  cv::Mat inside(height, width, CV_32F, cv::Scalar(0)), warped;
  const int m = std::min({margin, width / 4, height / 4});
  inside(cv::Rect(m, m, width - 2 * m, height - 2 * m)).setTo(1);
  cv::warpPerspective(inside, warped, H, inside.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  const torch::Tensor pixels = torch::from_blob(warped.ptr<float>(), {1, 1, height, width}).clone();
  return -torch::max_pool2d(-pixels, 8);  // a cell counts when all its 64 pixels do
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

// The student's logits on cached rows (features_8, or conv2b pooled to 1/4 stored in half precision).
torch::Tensor StudentLogits(FeatureNetwork& student, DistillationStudent kind, const torch::Tensor& cached) {
  if (kind == DistillationStudent::kDecoder) return student->keypoint_logits_of_features_8(cached);
  return student->keypoint_logits_of_pooled_conv2(cached.to(torch::kFloat));
}

// The student's logits on rows `rows` of the cache, in chunks (no gradient).
torch::Tensor LogitsOf(FeatureNetwork& student, DistillationStudent kind, const torch::Tensor& cache,
                       const torch::Tensor& rows) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> parts;
  for (int64_t i = 0; i < rows.numel(); i += 32) {
    parts.push_back(
        StudentLogits(student, kind, cache.index_select(0, rows.slice(0, i, std::min<int64_t>(i + 32, rows.numel())))));
  }
  return torch::cat(parts);
}

// The teacher with a keypoint branch that starts as a copy of the teacher's own conv3 block: every tensor the
// teacher's, so its map is the teacher's one-pass map until the branch trains.
SuperNCNModel WithKeypointBranch(const SuperNCNModel& teacher) {
  ModelArchitecture architecture = teacher->architecture();
  architecture.features.keypoint_branch = true;
  SuperNCNModel model(architecture);
  model->eval();
  torch::NoGradGuard no_grad;
  const auto copy = [](const torch::OrderedDict<std::string, torch::Tensor>& from,
                       torch::OrderedDict<std::string, torch::Tensor>& to) {
    const std::string conv3 = "features.encoder.conv3", bn3 = "features.encoder.bn3";
    for (const auto& t : from) {
      const std::string& key = t.key();
      to[key].copy_(t.value());
      if (key.rfind(conv3, 0) == 0 || key.rfind(bn3, 0) == 0) {
        to["features.keypoint_branch." + key.substr(std::string("features.encoder.").size())].copy_(t.value());
      }
    }
  };
  auto params = model->named_parameters(), buffers = model->named_buffers();
  copy(teacher->named_parameters(), params);
  copy(teacher->named_buffers(), buffers);
  return model;
}

}  // namespace

KeypointDistillationResult DistillKeypointDecoder(const KeypointDistillationOptions& o,
                                                  const std::string& command_line) {
  o.Check();
  torch::AutoGradMode grad_on(true);  // the steps need gradients, whatever the caller's mode
  at::set_num_threads(o.num_threads);
  torch::manual_seed(o.seed);
  fs::create_directories(o.run_dir);
  LoadedModel teacher = LoadCheckpoint(o.teacher_model);
  FeatureNetwork net = teacher.model->features;
  net->eval();  // BatchNorm by its running statistics throughout: the encoder's, and the decoder's too
  const bool conv3 = o.student == DistillationStudent::kConv3;
  // The student: the teacher's decoder itself, or the teacher with a keypoint branch (from student_init, or a copy of
  // the teacher's conv3 block), whose branch and decoder train.
  LoadedModel student_model = teacher;
  if (conv3 && o.student_init.empty()) {
    student_model.model = WithKeypointBranch(teacher.model);
  } else if (conv3) {
    student_model = LoadCheckpoint(o.student_init);
    if (!student_model.model->architecture().features.keypoint_branch) {
      throw CheckpointError(o.student_init + ": has no keypoint branch to go on training (--student conv3)");
    }
  }
  FeatureNetwork student = student_model.model->features;
  student->eval();

  std::vector<TrainingImageEntry> entries = ListTrainingImages(o.data, nullptr);
  if (entries.empty()) throw std::invalid_argument("KeypointDistillationOptions::data has no training images");
  std::mt19937 rng(o.seed);
  std::shuffle(entries.begin(), entries.end(), rng);
  if (o.max_images > 0 && static_cast<int>(entries.size()) > o.max_images) entries.resize(o.max_images);
  const int n = static_cast<int>(entries.size()), copies = 1 + o.degraded_copies + o.warped_copies;
  const int holdout = std::max(1, static_cast<int>(std::lround(n * o.holdout_fraction)));
  if (holdout >= n) throw std::invalid_argument("KeypointDistillationOptions: too few images to hold some out");
  const int h = o.height / 8, w = o.width / 8;

  // The cache, a row per copy: image i's clean features at row i * copies, its degraded copies after it, then its
  // warped ones; each row's target and the cells that count (all but the warped copies' border).
  const int64_t rows_total = int64_t{n} * copies;
  torch::Tensor features = conv3 ? torch::empty({rows_total, 64, o.height / 4, o.width / 4}, torch::kHalf)
                                 : torch::empty({rows_total, kFineFeatureChannels, h, w});
  torch::Tensor targets = torch::empty({rows_total, 65, h, w});
  torch::Tensor valid = torch::ones({rows_total, 1, h, w});
  {
    torch::NoGradGuard no_grad;
    // The teacher's adapted maps first: a webcam image's target may take its whole folder's.
    std::vector<cv::Mat> images(n), maps(n);
    std::vector<int> cameras(n);
    std::vector<bool> trains(n);
    {
      ProgressLine progress("the teacher's adapted maps", n);
      for (int i = 0; i < n; ++i) {
        cv::Mat gray;
        cv::cvtColor(LoadCentreCrop(entries[i].path, o.width, o.height), gray, cv::COLOR_BGR2GRAY);
        gray.convertTo(images[i], CV_32F, 1.0 / 255);
        maps[i] = KeypointProbabilityMap(net, images[i], o.teacher_warps, /*seed=*/0);
        cameras[i] = entries[i].camera;
        trains[i] = i >= holdout;
        progress.Update(i + 1);
      }
      progress.Finish();
    }
    if (o.webcam_mean_weight > 0) maps = BlendWithCameraMeans(maps, cameras, trains, o.webcam_mean_weight);
    ProgressLine progress("caching features", n);
    for (int i = 0; i < n; ++i) {
      const cv::Mat &gray32 = images[i], &adapted = maps[i];
      const auto as_tensor = [&](const cv::Mat& m) {
        return torch::from_blob(const_cast<float*>(m.ptr<float>()), {1, 1, o.height, o.width}).clone();
      };
      const torch::Tensor target = AdaptedMapCellTargets(as_tensor(adapted))[0];
      const torch::Tensor image = as_tensor(gray32)[0][0];
      for (int c = 0; c < copies; ++c) {
        const int64_t row = int64_t{i} * copies + c;
        torch::Tensor input = image, row_target = target;
        if (c > o.degraded_copies) {  // a warped copy, degraded half of the time
          const cv::Matx33d H(RandomHomography(&rng, o.width, o.height, HomographyOptions{}).data());
          cv::Mat warped_image, warped_map;
          cv::warpPerspective(gray32, warped_image, H, gray32.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
          cv::warpPerspective(adapted, warped_map, H, adapted.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
          input = as_tensor(warped_image)[0][0];
          if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.5) input = Degrade(input, &rng);
          row_target = AdaptedMapCellTargets(as_tensor(warped_map))[0];
          valid[row] = WarpedValidCells(H, o.width, o.height, /*margin=*/8)[0];
        } else if (c > 0) {
          input = Degrade(image, &rng);
        }
        targets[row] = row_target;
        const torch::Tensor input_image = input.view({1, 1, o.height, o.width});
        features[row] = conv3 ? torch::max_pool2d(net->dense_features(input_image, 2), 2)[0].to(torch::kHalf)
                              : net->dense_features(input_image, 8)[0];
      }
      progress.Update(i + 1);
    }
    progress.Finish();
  }
  // The held-out images' rows of copies [first, last).
  const auto held_out_rows = [&](int first, int last) {
    std::vector<int64_t> rows;
    for (int i = 0; i < holdout; ++i) {
      for (int c = first; c < last; ++c) rows.push_back(int64_t{i} * copies + c);
    }
    return torch::tensor(rows, torch::kLong);
  };
  const int first_warped = 1 + o.degraded_copies;
  const torch::Tensor held_clean = held_out_rows(0, 1), held_degraded = held_out_rows(1, first_warped),
                      held_warped = held_out_rows(first_warped, copies);
  const auto measure = [&](const torch::Tensor& rows, DistillationAgreement* a) {
    if (rows.numel() == 0) return;
    *a = MeasureAgreement(LogitsOf(student, o.student, features, rows), targets.index_select(0, rows),
                          valid.index_select(0, rows));
  };
  const auto measure_held_out = [&](DistillationAgreement* clean, DistillationAgreement* degraded,
                                    DistillationAgreement* warped) {
    measure(held_clean, clean);
    measure(held_degraded, degraded);
    measure(held_warped, warped);
  };
  KeypointDistillationResult result;
  result.train_images = n - holdout;
  result.holdout_images = holdout;
  measure_held_out(&result.before, &result.before_degraded, &result.before_warped);

  std::vector<torch::Tensor> parameters;
  for (auto& p : student->named_parameters()) {
    const std::string& key = p.key();
    const bool trains = key.rfind("keypoint_decoder.", 0) == 0 || (conv3 && key.rfind("keypoint_branch.", 0) == 0);
    p.value().set_requires_grad(trains);
    if (trains) parameters.push_back(p.value());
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
    const torch::Tensor loss = SoftCellCrossEntropy(StudentLogits(student, o.student, features.index_select(0, rows)),
                                                    targets.index_select(0, rows), valid.index_select(0, rows));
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
  for (auto& p : student->parameters()) p.set_requires_grad(true);
  measure_held_out(&result.after, &result.after_degraded, &result.after_warped);

  ModelProvenance provenance = teacher.provenance;
  provenance.command = command_line + " (the teacher's own: " + teacher.provenance.command + ")";
  provenance.data = "keypoint decoder distilled on " + std::to_string(result.train_images) +
                    " training images of the teacher's folders; the teacher: " + teacher.provenance.data;
  provenance.commit = GitHeadCommit();
  provenance.notes =
      std::string(conv3 ? "a keypoint branch (a conv3 block of its own) and the keypoint decoder beside "
                          "the teacher's descriptors"
                        : "keypoint decoder") +
      " distilled from the adapted map (" + std::to_string(o.teacher_warps) + " warps) of " + o.teacher_model +
      " over its frozen encoder, " + std::to_string(o.steps) + " steps, " + std::to_string(o.degraded_copies) +
      " degraded and " + std::to_string(o.warped_copies) + " warped copies an image" +
      (o.webcam_mean_weight > 0
           ? ", webcam targets " + std::to_string(o.webcam_mean_weight) + " their folder's mean adapted map"
           : std::string()) +
      (o.student_init.empty() ? std::string()
                              : ", going on from " + o.student_init + " (" + student_model.provenance.notes + ")") +
      "; the teacher: " + teacher.provenance.notes;
  SaveCheckpoint(o.output_model, student_model.model, provenance, /*trained=*/true);
  return result;
}

}  // namespace superncn
