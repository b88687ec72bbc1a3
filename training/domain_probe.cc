#include "training/domain_probe.h"

#include <torch/torch.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

#include "examples/synthetic_conditions.h"
#include "matcher/superncn_model.h"
#include "training/dataset.h"
#include "training/losses.h"
#include "util/image_files.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

struct Labelled {
  cv::Mat bgr;  // width x height
  Domain domain;
};

// Every photo in four conditions (day with photometric distortion, synthetic night, fog, snow).
void AddPhotos(const std::vector<std::string>& paths, const DomainProbeOptions& o, std::mt19937* rng,
               std::vector<Labelled>* out) {
  for (const auto& path : paths) {
    const cv::Mat base = LoadCentreCrop(path, o.width, o.height);
    for (const Domain d : {Domain::kDay, Domain::kNight, Domain::kFog, Domain::kSnow}) {
      cv::Mat img = base.clone();
      PhotometricDistortion(&img, rng);
      ApplySyntheticDomain(&img, d, rng);
      out->push_back({img, d});
    }
  }
}

void AddWebcams(const std::vector<std::string>& dirs, const DomainProbeOptions& o, std::vector<Labelled>* out) {
  for (const auto& dir : dirs) {
    for (const auto& name : ListImageNames(dir)) {
      Domain d;
      if (!DomainFromCaptureTime(name, &d)) continue;
      out->push_back({LoadCentreCrop((fs::path(dir) / name).string(), o.width, o.height), d});
    }
  }
}

// Frozen encoder features at 1/16: [N, 256, h/16, w/16].
torch::Tensor EncodeAll(SuperNCNModel& model, const std::vector<Labelled>& images) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> features;
  for (size_t i = 0; i < images.size(); i += 16) {
    std::vector<torch::Tensor> batch;
    for (size_t j = i; j < std::min(images.size(), i + 16); ++j) {
      cv::Mat gray;
      cv::cvtColor(images[j].bgr, gray, cv::COLOR_BGR2GRAY);
      gray.convertTo(gray, CV_32F, 1.0 / 255);
      batch.push_back(torch::from_blob(gray.data, {1, 1, gray.rows, gray.cols}, torch::kFloat).clone());
    }
    features.push_back(model->features->forward(torch::cat(batch)).features_16);
  }
  return torch::cat(features);
}

torch::Tensor Labels(const std::vector<Labelled>& images) {
  std::vector<int64_t> l;
  for (const auto& i : images) l.push_back(static_cast<int64_t>(i.domain));
  return torch::tensor(l);
}

double Accuracy(DomainClassifier& classifier, const torch::Tensor& x, const torch::Tensor& y) {
  torch::NoGradGuard no_grad;
  classifier->eval();
  return (classifier->forward(x).argmax(1) == y).to(torch::kFloat).mean().item<double>();
}

}  // namespace

void DomainProbeOptions::Check() const {
  if (model_path.empty()) throw std::invalid_argument("DomainProbeOptions::model_path is required");
  if (photo_dirs.empty() && train_webcam_dirs.empty()) throw std::invalid_argument("DomainProbeOptions: no images");
  if (width % 16 || height % 16 || width < 64 || height < 64) {
    throw std::invalid_argument("DomainProbeOptions: width and height must be multiples of 16, >= 64");
  }
  if (epochs < 1 || batch < 1 || learning_rate <= 0 || num_threads < 1) {
    throw std::invalid_argument("DomainProbeOptions: epochs, batch, learning_rate and num_threads must be positive");
  }
}

DomainProbeResult RunDomainProbe(const DomainProbeOptions& o) {
  o.Check();
  at::set_num_threads(o.num_threads);
  torch::manual_seed(o.seed);
  std::mt19937 rng(o.seed);
  std::vector<std::string> train_photos, test_photos;
  for (const auto& dir : o.photo_dirs) {
    const auto names = ListImageNames(dir);
    const auto held_out = ValidationSplit(names, o.validation_fraction, o.split_seed);
    for (const auto& name : names) {
      const bool test = std::binary_search(held_out.begin(), held_out.end(), name);
      (test ? test_photos : train_photos).push_back((fs::path(dir) / name).string());
    }
  }
  std::shuffle(train_photos.begin(), train_photos.end(), rng);
  if (o.max_train_photos > 0 && static_cast<int>(train_photos.size()) > o.max_train_photos) {
    train_photos.resize(o.max_train_photos);
  }
  std::vector<Labelled> train, test;
  AddPhotos(train_photos, o, &rng, &train);
  AddWebcams(o.train_webcam_dirs, o, &train);
  AddPhotos(test_photos, o, &rng, &test);
  AddWebcams(o.test_webcam_dirs, o, &test);
  if (train.empty() || test.empty()) throw std::runtime_error("domain probe: no training or no test images");

  LoadedModel loaded = LoadCheckpoint(o.model_path);
  loaded.model->eval();
  const torch::Tensor x_train = EncodeAll(loaded.model, train), x_test = EncodeAll(loaded.model, test);
  const torch::Tensor y_train = Labels(train), y_test = Labels(test);

  DomainClassifier classifier(static_cast<int>(x_train.size(1)), kNumDomains);
  torch::optim::Adam optimizer(classifier->parameters(), torch::optim::AdamOptions(o.learning_rate));
  const int64_t n = x_train.size(0);
  for (int epoch = 0; epoch < o.epochs; ++epoch) {
    classifier->train();
    const torch::Tensor order = torch::randperm(n, torch::kLong);
    for (int64_t i = 0; i < n; i += o.batch) {
      const torch::Tensor idx = order.slice(0, i, std::min(n, i + o.batch));
      const auto loss = torch::nn::functional::cross_entropy(classifier->forward(x_train.index_select(0, idx)),
                                                             y_train.index_select(0, idx));
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
    }
  }
  DomainProbeResult r;
  r.num_train = static_cast<int>(n);
  r.num_test = static_cast<int>(x_test.size(0));
  r.train_accuracy = Accuracy(classifier, x_train, y_train);
  r.test_accuracy = Accuracy(classifier, x_test, y_test);
  r.test_counts.assign(kNumDomains, 0);
  for (const auto& t : test) ++r.test_counts[static_cast<int>(t.domain)];
  r.chance = static_cast<double>(*std::max_element(r.test_counts.begin(), r.test_counts.end())) / r.num_test;
  return r;
}

}  // namespace superncn
