#include "training/dataset.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "colmap_db/image_integrity.h"
#include "formats/strecha_cameras.h"
#include "matcher/coordinates.h"
#include "matcher/corner_map.h"
#include "matcher/keypoint_adaptation.h"
#include "matcher/keypoint_map.h"
#include "matcher/superncn_model.h"
#include "util/image_files.h"
#include "util/logging.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

// The image shrunk so that its long side is at most max_side (never enlarged).
cv::Mat ShrinkToMaxSide(const cv::Mat& image, int max_side) {
  const double s = std::min(1.0, static_cast<double>(max_side) / std::max(image.cols, image.rows));
  if (s >= 1.0) return image;
  cv::Mat out;
  cv::resize(image, out, cv::Size(), s, s, cv::INTER_AREA);
  return out;
}

cv::Mat LoadColour(const std::string& path) { return DecodeImage(path, ImageColour::kBgr); }

cv::Mat LoadResized(const std::string& path, int max_side) { return ShrinkToMaxSide(LoadColour(path), max_side); }

std::vector<cv::Point2f> Transform(const std::vector<cv::Point2f>& pts, const cv::Matx33d& H, const cv::Size& size) {
  std::vector<cv::Point2f> out;
  for (const auto& p : pts) {
    const cv::Vec3d q = H * cv::Vec3d(p.x, p.y, 1.0);
    const cv::Point2f r(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
    if (r.x >= 0 && r.y >= 0 && r.x <= size.width - 1 && r.y <= size.height - 1) out.push_back(r);
  }
  return out;
}

cv::Mat ToGray(const cv::Mat& bgr) {
  cv::Mat g;
  cv::cvtColor(bgr, g, cv::COLOR_BGR2GRAY);
  g.convertTo(g, CV_32F, 1.0 / 255.0);
  return g;
}

// A random crop (with the image scaled up first when it is smaller than the crop): returns the crop and the affine
// map from image pixels to crop pixels.
cv::Mat RandomCrop(const cv::Mat& img, int w, int h, std::mt19937* rng, cv::Matx33d* image_to_crop) {
  const double s = std::max({1.0, static_cast<double>(w) / img.cols, static_cast<double>(h) / img.rows});
  cv::Mat scaled = img;
  if (s > 1.0) cv::resize(img, scaled, cv::Size(), s, s, cv::INTER_LINEAR);
  std::uniform_int_distribution<int> x(0, scaled.cols - w), y(0, scaled.rows - h);
  const int x0 = x(*rng), y0 = y(*rng);
  // Scaling maps pixel centres: p' = (p + 0.5) s - 0.5.
  *image_to_crop = cv::Matx33d(s, 0, 0.5 * s - 0.5 - x0, 0, s, 0.5 * s - 0.5 - y0, 0, 0, 1);
  return scaled(cv::Rect(x0, y0, w, h)).clone();
}

}  // namespace

std::vector<std::string> ValidationSplit(const std::vector<std::string>& names, double fraction, unsigned seed) {
  std::vector<std::string> shuffled = names;
  std::sort(shuffled.begin(), shuffled.end());
  std::mt19937 rng(seed);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  shuffled.resize(static_cast<size_t>(std::lround(fraction * shuffled.size())));
  std::sort(shuffled.begin(), shuffled.end());
  return shuffled;
}

std::vector<cv::Point2f> TeacherKeypoints(const cv::Mat& gray, int max_keypoints, int warps, std::mt19937* rng) {
  const std::vector<cv::Matx33d> homographies = DrawAdaptationHomographies(rng, warps, gray.cols, gray.rows);
  cv::Mat image;
  gray.convertTo(image, CV_32F, 1.0 / 255.0);
  const cv::Mat adapted =
      AdaptedMap(image, ShiTomasiResponse(image), homographies, ShiTomasiResponse, AdaptationBorder::kReflect);
  return StrongestLocalMaxima(adapted, max_keypoints);
}

std::vector<cv::Point2f> StrongestLocalMaxima(const cv::Mat& response, int max_keypoints) {
  if (response.type() != CV_32F) throw std::invalid_argument("StrongestLocalMaxima needs a CV_32F map");
  cv::Mat dilated;
  cv::dilate(response, dilated, cv::Mat::ones(9, 9, CV_8U));
  double max_value = 0;
  cv::minMaxLoc(response, nullptr, &max_value);
  std::vector<std::pair<float, cv::Point2f>> candidates;
  for (int y = 4; y < response.rows - 4; ++y) {
    for (int x = 4; x < response.cols - 4; ++x) {
      const float v = response.at<float>(y, x);
      if (v >= dilated.at<float>(y, x) && v > 0.01 * max_value) candidates.push_back({v, cv::Point2f(x, y)});
    }
  }
  std::sort(candidates.begin(), candidates.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<cv::Point2f> out;
  for (size_t i = 0; i < candidates.size() && static_cast<int>(i) < max_keypoints; ++i)
    out.push_back(candidates[i].second);
  return out;
}

KeypointTeacher::KeypointTeacher(const DatasetOptions& options) : warps_(options.adaptation_warps) {
  if (options.teacher_model.empty()) return;
  // Any checkpoint: a shipped model or a run's stage1.pt (saved unmarked, as every unfinished model).
  model_features_ = LoadCheckpoint(options.teacher_model).model->features;
  model_features_->eval();
}

std::vector<cv::Point2f> KeypointTeacher::Keypoints(const cv::Mat& gray, int max_keypoints, std::mt19937* rng) const {
  if (!model_features_) return TeacherKeypoints(gray, max_keypoints, warps_, rng);
  // The network's grid (coordinates.h): both sides rounded to multiples of 16, no size limit.
  const ResizeTransform grid = MakeResizeTransform(gray.cols, gray.rows, std::numeric_limits<int>::max());
  cv::Mat image;
  cv::resize(gray, image, cv::Size(grid.net_width, grid.net_height), 0, 0, cv::INTER_AREA);
  image.convertTo(image, CV_32F, 1.0 / 255.0);
  const unsigned seed = (*rng)();
  std::vector<cv::Point2f> out;
  for (const auto& p :
       StrongestLocalMaxima(KeypointProbabilityMap(model_features_, image, warps_, seed), max_keypoints)) {
    // COLMAP's corner convention back to the labels' pixel centres at integers.
    const cv::Point2d xy = NetworkToColmap(grid, p) - cv::Point2d(0.5, 0.5);
    out.emplace_back(std::clamp(static_cast<float>(std::lround(xy.x)), 0.f, gray.cols - 1.f),
                     std::clamp(static_cast<float>(std::lround(xy.y)), 0.f, gray.rows - 1.f));
  }
  return out;
}

cv::Mat LoadCentreCrop(const std::string& path, int w, int h) {
  cv::Mat img = LoadColour(path);
  const double s = std::max(static_cast<double>(w) / img.cols, static_cast<double>(h) / img.rows);
  cv::resize(img, img, cv::Size(), s, s, s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  return img(cv::Rect((img.cols - w) / 2, (img.rows - h) / 2, w, h)).clone();
}

std::vector<TrainingImageEntry> ListTrainingImages(const DatasetOptions& options,
                                                   std::vector<std::string>* validation) {
  std::vector<TrainingImageEntry> entries;
  for (const auto& dir : options.photo_dirs) {
    const auto names = ListImageNames(dir);
    const auto held_out = ValidationSplit(names, options.validation_fraction, options.split_seed);
    for (const auto& name : held_out) {
      if (validation) validation->push_back((fs::path(dir) / name).string());
    }
    for (const auto& name : names) {
      if (std::binary_search(held_out.begin(), held_out.end(), name)) continue;
      entries.push_back({(fs::path(dir) / name).string(), Domain::kDay, -1});
    }
  }
  for (size_t c = 0; c < options.webcam_dirs.size(); ++c) {
    for (const auto& name : ListImageNames(options.webcam_dirs[c])) {
      Domain d = Domain::kDay;
      if (!DomainFromCaptureTime(name, &d)) d = Domain::kDay;
      entries.push_back({(fs::path(options.webcam_dirs[c]) / name).string(), d, static_cast<int>(c)});
    }
  }
  return entries;
}

PackedTrainingSet PackTrainingSet(const DatasetOptions& options, int width, int height, int max_keypoints) {
  options.Check();
  if (width < 64 || height < 64 || max_keypoints < 1) {
    throw std::invalid_argument("PackTrainingSet: width and height must be >= 64, max_keypoints >= 1");
  }
  const std::vector<TrainingImageEntry> entries = ListTrainingImages(options, nullptr);
  int num_photos = 0;
  for (const auto& e : entries) num_photos += e.camera < 0;
  if (entries.empty()) throw std::invalid_argument("PackTrainingSet: no training images in the folders");
  const int64_t n = static_cast<int64_t>(entries.size());
  PackedTrainingSet set;
  set.images = torch::empty({n, height, width}, torch::kUInt8);
  set.keypoints = torch::full({n, max_keypoints, 2}, -1, torch::kInt16);
  set.num_keypoints = torch::zeros({n}, torch::kLong);
  set.domains = torch::empty({n}, torch::kLong);
  set.cameras = torch::empty({n}, torch::kLong);
  const KeypointTeacher teacher(options);
  std::mt19937 rng(options.split_seed + 1);
  for (int64_t i = 0; i < n; ++i) {
    cv::Mat gray;
    cv::cvtColor(LoadCentreCrop(entries[i].path, width, height), gray, cv::COLOR_BGR2GRAY);
    std::memcpy(set.images[i].data_ptr<uint8_t>(), gray.data, static_cast<size_t>(width) * height);
    const auto keypoints = teacher.Keypoints(gray, max_keypoints, &rng);
    const torch::Tensor row = set.keypoints[i];  // a view: written through
    auto k = row.accessor<int16_t, 2>();
    for (size_t j = 0; j < keypoints.size(); ++j) {
      k[j][0] = static_cast<int16_t>(std::lround(keypoints[j].x));
      k[j][1] = static_cast<int16_t>(std::lround(keypoints[j].y));
    }
    set.num_keypoints[i] = static_cast<int64_t>(keypoints.size());
    set.domains[i] = static_cast<int64_t>(entries[i].domain);
    set.cameras[i] = entries[i].camera;
  }
  set.description = std::to_string(num_photos) + " photos (validation held out: fraction " +
                    std::to_string(options.validation_fraction) + ", seed " + std::to_string(options.split_seed) +
                    ") and " + std::to_string(n - num_photos) + " webcam images of " +
                    std::to_string(options.webcam_dirs.size()) + " cameras, " + std::to_string(width) + " x " +
                    std::to_string(height) + " gray, " + std::to_string(max_keypoints) + " teacher keypoints; folders:";
  for (const auto& d : options.photo_dirs) set.description += " photos:" + d;
  for (const auto& d : options.webcam_dirs) set.description += " webcam:" + d;
  return set;
}

TrainingSet::TrainingSet(const DatasetOptions& options) : options_(options) {
  options.Check();
  const KeypointTeacher teacher(options);  // a teacher model that cannot load fails before the images do
  std::mt19937 rng(options.split_seed + 1);
  for (const auto& entry : ListTrainingImages(options, &validation_)) {
    TrainingImage img;
    img.name = entry.path;
    img.bgr = LoadResized(img.name, options.max_side);
    img.domain = entry.domain;
    img.camera = entry.camera;
    if (img.camera < 0) {
      ++num_photos_;
    } else {
      if (cameras_.size() <= static_cast<size_t>(img.camera)) cameras_.resize(img.camera + 1);
      cameras_[img.camera].push_back(static_cast<int>(images_.size()));
    }
    images_.push_back(std::move(img));
  }
  for (size_t i = 0; i < images_.size(); ++i) {
    cv::Mat gray;
    cv::cvtColor(images_[i].bgr, gray, cv::COLOR_BGR2GRAY);
    images_[i].keypoints = teacher.Keypoints(gray, options.max_teacher_keypoints, &rng);
    // A teacher model takes minutes over a few hundred images: say how far it is.
    if (teacher.is_model() && (i + 1) % 100 == 0)
      Log(LogLevel::kInfo) << "  labelled " << i + 1 << " of " << images_.size() << "\n";
  }
  for (const auto& scene : options.multiview_dirs) {
    const int first = static_cast<int>(multiview_images_.size());
    for (const auto& [path, camera] : ReadStrechaScene(scene)) {
      MultiviewImage view;
      const cv::Mat original = LoadColour(path);
      view.image.name = path;
      view.image.bgr = ShrinkToMaxSide(original, options.max_side);
      // K is in the file's pixels; the loaded image is scaled (pixel centres: p' = (p + 0.5) s - 0.5).
      const double sx = static_cast<double>(view.image.bgr.cols) / original.cols;
      const double sy = static_cast<double>(view.image.bgr.rows) / original.rows;
      const Homography scale{sx, 0, 0.5 * sx - 0.5, 0, sy, 0.5 * sy - 0.5, 0, 0, 1};
      view.camera = camera;
      view.camera.K = Multiply(scale, camera.K);
      cv::Mat gray;
      cv::cvtColor(view.image.bgr, gray, cv::COLOR_BGR2GRAY);
      view.image.keypoints = teacher.Keypoints(gray, options.max_teacher_keypoints, &rng);
      multiview_images_.push_back(std::move(view));
    }
    const int end = static_cast<int>(multiview_images_.size());
    for (int i = first; i < end; ++i) {
      for (int j = i + 1; j < end && j - i <= options.multiview_max_gap; ++j) multiview_pairs_.emplace_back(i, j);
    }
  }
}

PairSample TrainingSet::MultiviewPair(int ia, int ib, std::mt19937* rng) const {
  const int w = options_.crop_width, h = options_.crop_height;
  const MultiviewImage& va = multiview_images_[ia];
  const MultiviewImage& vb = multiview_images_[ib];
  // The same crop window in both views: neighbouring views overlap most there.
  std::mt19937 crop_rng((*rng)());
  std::mt19937 crop_rng_b = crop_rng;
  cv::Matx33d to_crop_a, to_crop_b;
  cv::Mat a = RandomCrop(va.image.bgr, w, h, &crop_rng, &to_crop_a);
  cv::Mat b = RandomCrop(vb.image.bgr, w, h, &crop_rng_b, &to_crop_b);
  PairSample s;
  s.H = IdentityHomography();
  s.valid_b = cv::Mat(b.size(), CV_32F, cv::Scalar(1));
  Homography ma, mb;
  for (int k = 0; k < 9; ++k) {
    ma[k] = to_crop_a.val[k];
    mb[k] = to_crop_b.val[k];
  }
  s.F = TransformFundamental(FundamentalFromCameras(va.camera, vb.camera), ma, mb);
  PhotometricDistortion(&a, rng);
  PhotometricDistortion(&b, rng);
  s.gray_a = ToGray(a);
  s.gray_b = ToGray(b);
  s.domain_a = s.domain_b = Domain::kDay;
  s.keypoints_a = Transform(va.image.keypoints, to_crop_a, a.size());
  s.keypoints_b = Transform(vb.image.keypoints, to_crop_b, b.size());
  return s;
}

PairSample TrainingSet::PhotoPair(const TrainingImage& image, std::mt19937* rng) const {
  const int w = options_.crop_width, h = options_.crop_height;
  cv::Matx33d to_crop;
  cv::Mat a = RandomCrop(image.bgr, w, h, rng, &to_crop);
  PairSample s;
  s.H = RandomHomography(rng, w, h, options_.homography);
  cv::Mat b;
  cv::warpPerspective(a, b, ToMatx(s.H), a.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpPerspective(cv::Mat(a.size(), CV_32F, cv::Scalar(1)), s.valid_b, ToMatx(s.H), a.size(), cv::INTER_NEAREST);
  std::uniform_real_distribution<double> u(0, 1);
  s.domain_a = Domain::kDay;
  s.domain_b = Domain::kDay;
  if (u(*rng) < options_.synthetic_domain_probability) {
    const Domain choices[] = {Domain::kNight, Domain::kFog, Domain::kSnow};
    s.domain_b = choices[std::uniform_int_distribution<int>(0, 2)(*rng)];
  }
  PhotometricDistortion(&a, rng);
  PhotometricDistortion(&b, rng);
  ApplySyntheticDomain(&b, s.domain_b, rng);
  s.gray_a = ToGray(a);
  s.gray_b = ToGray(b);
  s.keypoints_a = Transform(image.keypoints, to_crop, a.size());
  s.keypoints_b = Transform(s.keypoints_a, ToMatx(s.H), a.size());
  return s;
}

PairSample TrainingSet::WebcamPair(const TrainingImage& ia, const TrainingImage& ib, std::mt19937* rng) const {
  const int w = options_.crop_width, h = options_.crop_height;
  // The same crop of both captures (static camera: identity ground truth), then B warped.
  cv::Matx33d to_crop;
  std::mt19937 crop_rng((*rng)());
  std::mt19937 crop_rng_b = crop_rng;
  cv::Mat a = RandomCrop(ia.bgr, w, h, &crop_rng, &to_crop);
  cv::Matx33d to_crop_b;
  cv::Mat b0 = RandomCrop(ib.bgr, w, h, &crop_rng_b, &to_crop_b);
  PairSample s;
  s.H = RandomHomography(rng, w, h, options_.homography);
  cv::Mat b;
  cv::warpPerspective(b0, b, ToMatx(s.H), b0.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpPerspective(cv::Mat(a.size(), CV_32F, cv::Scalar(1)), s.valid_b, ToMatx(s.H), a.size(), cv::INTER_NEAREST);
  PhotometricDistortion(&a, rng);
  PhotometricDistortion(&b, rng);
  s.gray_a = ToGray(a);
  s.gray_b = ToGray(b);
  s.domain_a = ia.domain;
  s.domain_b = ib.domain;
  s.keypoints_a = Transform(ia.keypoints, to_crop, a.size());
  s.keypoints_b = Transform(Transform(ib.keypoints, to_crop_b, a.size()), ToMatx(s.H), a.size());
  return s;
}

PairSample TrainingSet::Sample(std::mt19937* rng) const {
  std::uniform_real_distribution<double> u(0, 1);
  const bool only_multiview = images_.empty();
  if (!multiview_pairs_.empty() && (only_multiview || u(*rng) < options_.multiview_probability)) {
    const auto& [a, b] = multiview_pairs_[std::uniform_int_distribution<size_t>(0, multiview_pairs_.size() - 1)(*rng)];
    return u(*rng) < 0.5 ? MultiviewPair(a, b, rng) : MultiviewPair(b, a, rng);
  }
  // Half the pairs from webcams (real cross-condition pairs) when there are any.
  if (!cameras_.empty() && (num_photos_ == 0 || u(*rng) < 0.5)) {
    const auto& cam = cameras_[std::uniform_int_distribution<size_t>(0, cameras_.size() - 1)(*rng)];
    if (cam.size() >= 2) {
      std::uniform_int_distribution<size_t> pick(0, cam.size() - 1);
      const size_t i = pick(*rng);
      size_t j = pick(*rng);
      while (j == i) j = pick(*rng);
      return WebcamPair(images_[cam[i]], images_[cam[j]], rng);
    }
  }
  return PhotoPair(images_[std::uniform_int_distribution<int>(0, std::max(0, num_photos_ - 1))(*rng)], rng);
}

}  // namespace superncn
