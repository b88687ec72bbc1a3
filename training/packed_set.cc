#include "training/packed_set.h"

#include <map>
#include <stdexcept>

#include "matcher/feature_network.h"
#include "training/losses.h"
#include "training/tensor_augment.h"

namespace superncn {

namespace {

// A packed image's keypoints moved into a crop at (x0, y0) and optionally warped; only those inside are kept.
std::vector<float> CropKeypoints(const PackedTrainingSet& set, int64_t index, int x0, int y0, int w, int h,
                                 const Homography* warp) {
  std::vector<float> xy;
  const torch::Tensor k = set.keypoints[index];
  const int64_t n = set.num_keypoints[index].item<int64_t>();
  const auto ka = k.accessor<int16_t, 2>();
  for (int64_t i = 0; i < n; ++i) {
    double x = ka[i][0] - x0, y = ka[i][1] - y0;
    if (warp && !ApplyHomography(*warp, x, y, &x, &y)) continue;
    if (x >= 0 && y >= 0 && x <= w - 1 && y <= h - 1)
      xy.insert(xy.end(), {static_cast<float>(x), static_cast<float>(y)});
  }
  return xy;
}

// A random crop origin of a w x h crop inside the packed images.
void RandomCropOrigin(const PackedTrainingSet& set, int w, int h, std::mt19937* rng, int* x0, int* y0) {
  *x0 = std::uniform_int_distribution<int>(0, static_cast<int>(set.images.size(2)) - w)(*rng);
  *y0 = std::uniform_int_distribution<int>(0, static_cast<int>(set.images.size(1)) - h)(*rng);
}

torch::Tensor Crop(const PackedTrainingSet& set, int64_t index, int x0, int y0, int w, int h) {
  return set.images[index].narrow(0, y0, h).narrow(1, x0, w).to(torch::kFloat) / 255.0;
}

}  // namespace

void PackedTrainingSet::Check() const {
  if (!images.defined() || images.dim() != 3 || images.scalar_type() != torch::kUInt8 || images.size(0) < 1) {
    throw std::invalid_argument("PackedTrainingSet: images must be [N, H, W] uint8 with N >= 1");
  }
  const int64_t n = images.size(0);
  if (!keypoints.defined() || keypoints.dim() != 3 || keypoints.size(0) != n || keypoints.size(2) != 2 ||
      keypoints.scalar_type() != torch::kInt16) {
    throw std::invalid_argument("PackedTrainingSet: keypoints must be [N, K, 2] int16");
  }
  for (const auto& [t, what] :
       {std::pair{num_keypoints, "num_keypoints"}, {domains, "domains"}, {cameras, "cameras"}}) {
    if (!t.defined() || t.dim() != 1 || t.size(0) != n || t.scalar_type() != torch::kLong) {
      throw std::invalid_argument(std::string("PackedTrainingSet: ") + what + " must be [N] int64");
    }
  }
  if ((num_keypoints < 0).any().item<bool>() || (num_keypoints > keypoints.size(1)).any().item<bool>()) {
    throw std::invalid_argument("PackedTrainingSet: num_keypoints out of [0, K]");
  }
  if ((domains < 0).any().item<bool>() || (domains >= kNumDomains).any().item<bool>()) {
    throw std::invalid_argument("PackedTrainingSet: a domain label is out of range");
  }
}

void SavePackedTrainingSet(const PackedTrainingSet& set, const std::string& path) {
  set.Check();
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string("superncn-packed-training-set-1")));
  archive.write("description", c10::IValue(set.description));
  archive.write("images", set.images);
  archive.write("keypoints", set.keypoints);
  archive.write("num_keypoints", set.num_keypoints);
  archive.write("domains", set.domains);
  archive.write("cameras", set.cameras);
  archive.save_to(path);
}

PackedTrainingSet LoadPackedTrainingSet(const std::string& path) {
  torch::serialize::InputArchive archive;
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    throw std::runtime_error(path + ": not a readable libtorch archive: " + e.what_without_backtrace());
  }
  c10::IValue format, description;
  if (!archive.try_read("format", format) || !format.isString() ||
      format.toStringRef() != "superncn-packed-training-set-1") {
    throw std::runtime_error(path + ": not a SuperNCN packed training set (format superncn-packed-training-set-1)");
  }
  PackedTrainingSet set;
  if (archive.try_read("description", description) && description.isString())
    set.description = description.toStringRef();
  for (auto& [name, tensor] : std::map<std::string, torch::Tensor*>{{"images", &set.images},
                                                                    {"keypoints", &set.keypoints},
                                                                    {"num_keypoints", &set.num_keypoints},
                                                                    {"domains", &set.domains},
                                                                    {"cameras", &set.cameras}}) {
    if (!archive.try_read(name, *tensor)) throw std::runtime_error(path + ": tensor '" + name + "' is missing");
  }
  try {
    set.Check();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  return set;
}

PackedSampler::PackedSampler(PackedTrainingSet set, const DatasetOptions& options)
    : set_(std::move(set)), options_(options) {
  set_.Check();
  if (options.crop_width > set_.images.size(2) || options.crop_height > set_.images.size(1)) {
    throw std::invalid_argument("PackedSampler: the crop (" + std::to_string(options.crop_width) + " x " +
                                std::to_string(options.crop_height) + ") is larger than the packed images (" +
                                std::to_string(set_.images.size(2)) + " x " + std::to_string(set_.images.size(1)) +
                                ")");
  }
  std::map<int64_t, std::vector<int64_t>> by_camera;
  for (int64_t i = 0; i < set_.size(); ++i) {
    const int64_t c = set_.cameras[i].item<int64_t>();
    if (c < 0)
      photos_.push_back(i);
    else
      by_camera[c].push_back(i);
  }
  for (auto& [c, indices] : by_camera) {
    if (indices.size() >= 2) cameras_.push_back(indices);
  }
  if (photos_.empty() && cameras_.empty())
    throw std::invalid_argument("PackedSampler: no photo and no camera with 2 captures");
}

Stage1Pair PackedSampler::PhotoPair(int64_t index, std::mt19937* rng) const {
  const int w = options_.crop_width, h = options_.crop_height;
  int x0, y0;
  RandomCropOrigin(set_, w, h, rng, &x0, &y0);
  Stage1Pair p;
  p.H = RandomHomography(rng, w, h, options_.homography);
  p.a = Crop(set_, index, x0, y0, w, h);
  p.b = WarpImage(p.a, p.H, &p.valid_b);
  std::uniform_real_distribution<double> u(0, 1);
  if (u(*rng) < options_.synthetic_domain_probability) {
    const Domain choices[] = {Domain::kNight, Domain::kFog, Domain::kSnow};
    p.domain_b = choices[std::uniform_int_distribution<int>(0, 2)(*rng)];
  }
  p.a = PhotometricDistortionGray(p.a, rng);
  p.b = SyntheticDomainGray(PhotometricDistortionGray(p.b, rng), p.domain_b, rng);
  p.keypoints_a = CropKeypoints(set_, index, x0, y0, w, h, nullptr);
  p.keypoints_b = CropKeypoints(set_, index, x0, y0, w, h, &p.H);
  return p;
}

Stage1Pair PackedSampler::WebcamPair(int64_t ia, int64_t ib, std::mt19937* rng) const {
  const int w = options_.crop_width, h = options_.crop_height;
  // The same crop of both captures (static camera: identity ground truth), then B warped.
  int x0, y0;
  RandomCropOrigin(set_, w, h, rng, &x0, &y0);
  Stage1Pair p;
  p.H = RandomHomography(rng, w, h, options_.homography);
  p.a = PhotometricDistortionGray(Crop(set_, ia, x0, y0, w, h), rng);
  p.b = PhotometricDistortionGray(WarpImage(Crop(set_, ib, x0, y0, w, h), p.H, &p.valid_b), rng);
  p.domain_a = static_cast<Domain>(set_.domains[ia].item<int64_t>());
  p.domain_b = static_cast<Domain>(set_.domains[ib].item<int64_t>());
  p.keypoints_a = CropKeypoints(set_, ia, x0, y0, w, h, nullptr);
  p.keypoints_b = CropKeypoints(set_, ib, x0, y0, w, h, &p.H);
  return p;
}

Stage1Batch PackedSampler::Sample(int pairs, std::mt19937* rng) const {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Stage1Pair> drawn;
  for (int i = 0; i < pairs; ++i) {
    if (!cameras_.empty() && (photos_.empty() || u(*rng) < 0.5)) {
      const auto& cam = cameras_[std::uniform_int_distribution<size_t>(0, cameras_.size() - 1)(*rng)];
      std::uniform_int_distribution<size_t> pick(0, cam.size() - 1);
      const size_t a = pick(*rng);
      size_t b = pick(*rng);
      while (b == a) b = pick(*rng);
      drawn.push_back(WebcamPair(cam[a], cam[b], rng));
    } else {
      drawn.push_back(PhotoPair(photos_[std::uniform_int_distribution<size_t>(0, photos_.size() - 1)(*rng)], rng));
    }
  }
  return MakeStage1Batch(drawn);
}

}  // namespace superncn
