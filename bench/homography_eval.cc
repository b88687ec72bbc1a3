#include "bench/homography_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

#include "bench/data_lines.h"
#include "colmap_db/image_integrity.h"
#include "examples/synthetic_conditions.h"
#include "matcher/coordinates.h"
#include "util/image_files.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

// B warped by a seeded homography; A keeps its key (its features are cached across pairs), B is unique to the pair.
HomographyPair Warped(const std::string& name, const std::string& key_a, const cv::Mat& a, const cv::Mat& b0,
                      std::mt19937* rng) {
  HomographyPair p;
  p.name = name;
  p.a = {key_a, a};
  p.b.key = name + "/warped";
  p.H = ToMatx(RandomHomography(rng, b0.cols, b0.rows, HomographyOptions{}));
  cv::warpPerspective(b0, p.b.gray, p.H, b0.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  return p;
}

std::vector<HomographyPair> DrawPairs(const std::vector<std::pair<std::string, cv::Mat>>& day,
                                      const std::vector<std::pair<std::string, cv::Mat>>& night,
                                      const std::string& folder, const HomographyPairsOptions& o) {
  std::vector<std::pair<size_t, size_t>> combos;
  for (size_t i = 0; i < day.size(); ++i) {
    for (size_t j = 0; j < night.size(); ++j) combos.emplace_back(i, j);
  }
  std::mt19937 rng(o.seed);
  std::shuffle(combos.begin(), combos.end(), rng);
  if (o.max_pairs > 0 && static_cast<int>(combos.size()) > o.max_pairs) combos.resize(o.max_pairs);
  std::sort(combos.begin(), combos.end());
  std::vector<HomographyPair> pairs;
  for (const auto& [i, j] : combos) {
    pairs.push_back(
        Warped(day[i].first + "|" + night[j].first, folder + "/" + day[i].first, day[i].second, night[j].second, &rng));
  }
  return pairs;
}

}  // namespace

cv::Mat LoadGray(const std::string& path, int max_size, cv::Size* original_size) {
  cv::Mat img = DecodeImage(path, ImageColour::kGray);
  if (original_size) *original_size = img.size();
  const double s = std::min(1.0, static_cast<double>(max_size) / std::max(img.cols, img.rows));
  if (s < 1.0) cv::resize(img, img, cv::Size(), s, s, cv::INTER_AREA);
  return img;
}

const ScaledView& ScaledViewCache::Load(const std::string& path) {
  auto it = views_.find(path);
  if (it != views_.end()) return it->second;
  cv::Size stored;
  ScaledView v;
  v.view = {path, LoadGray(path, max_size_, &stored)};
  v.sx = static_cast<double>(v.view.gray.cols) / stored.width;
  v.sy = static_cast<double>(v.view.gray.rows) / stored.height;
  return views_.emplace(path, std::move(v)).first->second;
}

std::vector<cv::Point2d> ScaledViewCache::ToStoredPixelCentres(const ScaledView& view,
                                                               const std::vector<cv::Point2f>& points) {
  std::vector<cv::Point2d> out;
  out.reserve(points.size());
  for (const auto& p : points) out.emplace_back(p.x / view.sx - 0.5, p.y / view.sy - 0.5);
  return out;
}

std::vector<HomographyPair> MakeWebcamDayNightPairs(const std::string& folder, const HomographyPairsOptions& o) {
  std::vector<std::pair<double, std::pair<std::string, cv::Mat>>> by_brightness;
  for (const auto& name : ListImageNames(folder)) {
    cv::Mat g = LoadGray((fs::path(folder) / name).string(), o.max_image_size);
    by_brightness.push_back({cv::mean(g)[0], {name, g}});
  }
  std::sort(by_brightness.begin(), by_brightness.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<std::pair<std::string, cv::Mat>> day, night;
  for (const auto& [b, img] : by_brightness) {
    if (b < 85) night.push_back(img);
    if (b >= 120) day.push_back(img);
  }
  // A camera whose nights are lit above the thresholds: its darkest quarter against its brightest half.
  const size_t n = by_brightness.size();
  if (night.size() < 3) {
    night.clear();
    for (size_t i = 0; i < n / 4; ++i) night.push_back(by_brightness[i].second);
  }
  if (day.size() < 3) {
    day.clear();
    for (size_t i = n - n / 2; i < n; ++i) day.push_back(by_brightness[i].second);
  }
  return DrawPairs(day, night, folder, o);
}

std::vector<HomographyPair> MakeConditionPairs(const std::string& folder, const std::string& conditions_file,
                                               const HomographyPairsOptions& o) {
  std::vector<std::pair<std::string, cv::Mat>> day, night;
  ForEachDataLine(conditions_file, [&](std::istringstream& ss, const std::string& where) {
    std::string name, condition;
    if (!(ss >> name >> condition)) throw std::runtime_error(where + ": expected `name condition`");
    if (condition == "day") day.emplace_back(name, LoadGray((fs::path(folder) / name).string(), o.max_image_size));
    if (condition == "night") night.emplace_back(name, LoadGray((fs::path(folder) / name).string(), o.max_image_size));
  });
  if (day.empty() || night.empty()) throw std::runtime_error(conditions_file + ": needs day and night images");
  return DrawPairs(day, night, folder, o);
}

std::vector<HomographyPair> MakeEvdPairs(const std::string& folder, const HomographyPairsOptions& o) {
  std::vector<HomographyPair> pairs;
  for (const auto& name : ListImageNames((fs::path(folder) / "1").string())) {
    const std::string stem = fs::path(name).stem().string();
    const std::string h_path = (fs::path(folder) / "h" / (stem + ".txt")).string();
    std::ifstream in(h_path);
    cv::Matx33d H;
    for (double& v : H.val) {
      if (!(in >> v)) throw std::runtime_error(h_path + ": expected 9 numbers (x2 ~ H x1)");
    }
    const std::string path_a = (fs::path(folder) / "1" / name).string(),
                      path_b = (fs::path(folder) / "2" / name).string();
    cv::Size full_a, full_b;
    HomographyPair p;
    p.name = stem;
    p.a = {path_a, LoadGray(path_a, o.max_image_size, &full_a)};
    p.b = {path_b, LoadGray(path_b, o.max_image_size, &full_b)};
    p.H = GridScaling(full_b, p.b.gray.size()) * H * GridScaling(full_a, p.a.gray.size()).inv();
    pairs.push_back(p);
  }
  if (pairs.empty()) throw std::runtime_error(folder + "/1: no images");
  return pairs;
}

std::vector<HomographyPair> MakePhotoWarpPairs(const std::vector<std::string>& photo_paths,
                                               const HomographyPairsOptions& o, bool with_night) {
  o.Check();
  // Draw by draw over the photos, so the first draw consumes the generator as the one-draw set always has.
  std::vector<std::pair<std::string, cv::Mat>> photos;
  for (const auto& path : photo_paths) {
    if (o.max_pairs > 0 && static_cast<int>(photos.size()) >= o.max_pairs) break;
    cv::Mat bgr = DecodeImage(path, ImageColour::kBgr);
    const double s = std::min(1.0, static_cast<double>(o.max_image_size) / std::max(bgr.cols, bgr.rows));
    if (s < 1.0) cv::resize(bgr, bgr, cv::Size(), s, s, cv::INTER_AREA);
    photos.emplace_back(path, bgr);
  }
  std::mt19937 rng(o.seed);
  std::vector<HomographyPair> pairs;
  for (int draw = 1; draw <= o.draws; ++draw) {
    for (const auto& [path, bgr] : photos) {
      cv::Mat night = bgr.clone();
      if (with_night) ApplySyntheticDomain(&night, Domain::kNight, &rng);
      cv::Mat a, b0;
      cv::cvtColor(bgr, a, cv::COLOR_BGR2GRAY);
      cv::cvtColor(night, b0, cv::COLOR_BGR2GRAY);
      const std::string name = fs::path(path).filename().string() + (draw > 1 ? "#" + std::to_string(draw) : "");
      pairs.push_back(Warped(name, path, a, b0, &rng));
    }
  }
  return pairs;
}

void HomographyPairsOptions::Check() const {
  if (max_image_size <= 0) throw std::invalid_argument("HomographyPairsOptions::max_image_size must be > 0");
  if (draws < 1) throw std::invalid_argument("HomographyPairsOptions::draws must be >= 1");
}

void WritePairResults(std::ostream& out, const std::string& set, const std::string& method, const std::string& label,
                      const std::vector<HomographyPairResult>& results) {
  for (const auto& r : results) {
    out << set << '\t' << method << '\t' << label << '\t' << r.name << '\t' << r.corner_error << '\t' << r.num_matches
        << '\t' << r.precision_3 << '\n';
  }
}

std::string CanonicalSetName(const std::string& set) {
  const size_t colon = set.find(':');
  if (colon == std::string::npos || colon + 1 == set.size()) return set;
  std::filesystem::path path = std::filesystem::weakly_canonical(std::filesystem::absolute(set.substr(colon + 1)));
  std::string normal = path.lexically_normal().string();
  while (normal.size() > 1 && normal.back() == '/') normal.pop_back();
  return set.substr(0, colon + 1) + normal;
}

std::map<PairResultsKey, std::vector<HomographyPairResult>> ReadPairResults(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::map<PairResultsKey, std::vector<HomographyPairResult>> out;
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    std::vector<std::string> fields;
    std::istringstream ss(line);
    for (std::string f; std::getline(ss, f, '\t');) fields.push_back(f);
    const std::string where = path + ":" + std::to_string(line_no);
    if (fields.size() != 7) throw std::runtime_error(where + ": expected 7 tab-separated fields");
    HomographyPairResult r;
    r.name = fields[3];
    try {
      r.corner_error = std::stod(fields[4]);
      r.num_matches = std::stoi(fields[5]);
      r.precision_3 = std::stod(fields[6]);
    } catch (const std::exception&) {
      throw std::runtime_error(where + ": corner error, matches and precision must be numbers");
    }
    out[{CanonicalSetName(fields[0]), fields[1], fields[2]}].push_back(r);
  }
  return out;
}

double SignTestPValue(int a, int b) {
  const int n = a + b, k = std::min(a, b);
  if (n == 0) return 1.0;
  // P(X <= k) for X ~ Binomial(n, 1/2), doubled: the terms C(n, i) / 2^n built in logs to stay finite.
  double tail = 0;
  for (int i = 0; i <= k; ++i) {
    tail += std::exp(std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0) - n * std::log(2.0));
  }
  return std::min(1.0, 2 * tail);
}

PairedOutcome ComparePairs(const std::vector<HomographyPairResult>& baseline,
                           const std::vector<HomographyPairResult>& candidate, double threshold) {
  if (baseline.size() != candidate.size()) {
    throw std::invalid_argument("ComparePairs: " + std::to_string(candidate.size()) + " candidate pairs against " +
                                std::to_string(baseline.size()) + " baseline pairs");
  }
  PairedOutcome o;
  for (size_t i = 0; i < candidate.size(); ++i) {
    // By position: the sets are drawn in one order, and photos of several folders may share a file name.
    if (candidate[i].name != baseline[i].name) {
      throw std::invalid_argument("ComparePairs: pair " + std::to_string(i + 1) + " is " + candidate[i].name +
                                  ", the baseline's " + baseline[i].name);
    }
    const bool b = baseline[i].corner_error < threshold, c = candidate[i].corner_error < threshold;
    (b && c ? o.both : b ? o.only_baseline : c ? o.only_candidate : o.neither) += 1;
  }
  o.p_value = SignTestPValue(o.only_baseline, o.only_candidate);
  return o;
}

double MeanCornerError(const cv::Matx33d& H_gt, const cv::Mat& H_est, const cv::Size& size) {
  if (H_est.empty()) return std::numeric_limits<double>::infinity();
  const cv::Matx33d He(H_est);
  double total = 0;
  for (const cv::Vec3d& c : {cv::Vec3d(0, 0, 1), cv::Vec3d(size.width - 1, 0, 1),
                             cv::Vec3d(size.width - 1, size.height - 1, 1), cv::Vec3d(0, size.height - 1, 1)}) {
    const cv::Vec3d g = H_gt * c, e = He * c;
    total += std::hypot(g[0] / g[2] - e[0] / e[2], g[1] / g[2] - e[1] / e[2]);
  }
  return total / 4;
}

double Repeatability(const std::vector<cv::Point2f>& ka, const std::vector<cv::Point2f>& kb, const cv::Matx33d& H,
                     const cv::Size& size_a, const cv::Size& size_b, double threshold) {
  // Keypoints of `from` mapped by M that land inside `to_size`, and how many have a keypoint of `to` within threshold.
  auto count = [threshold](const std::vector<cv::Point2f>& from, const std::vector<cv::Point2f>& to,
                           const cv::Matx33d& M, const cv::Size& to_size, int* inside, int* repeated) {
    for (const auto& p : from) {
      const cv::Vec3d q = M * cv::Vec3d(p.x, p.y, 1);
      const double x = q[0] / q[2], y = q[1] / q[2];
      if (!(x >= 0 && y >= 0 && x <= to_size.width - 1 && y <= to_size.height - 1)) continue;
      ++*inside;
      for (const auto& o : to) {
        if (std::hypot(o.x - x, o.y - y) <= threshold) {
          ++*repeated;
          break;
        }
      }
    }
  };
  int inside = 0, repeated = 0;
  count(ka, kb, H, size_b, &inside, &repeated);
  count(kb, ka, H.inv(), size_a, &inside, &repeated);
  return inside > 0 ? static_cast<double>(repeated) / inside : 0.0;
}

HomographyMetrics EvaluateHomography(const std::string& set_id, const std::vector<HomographyPair>& pairs,
                                     EvalMethod* method, std::vector<HomographyPairResult>* per_pair) {
  std::vector<ViewPair> views;
  for (const auto& p : pairs) views.emplace_back(&p.a, &p.b);
  method->Prepare(set_id, views);
  HomographyMetrics m;
  m.num_pairs = static_cast<int>(pairs.size());
  const std::vector<int> thresholds = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  for (int t : thresholds) m.precision[t] = 0;
  double seconds = 0, repeatability = 0;
  bool has_keypoints = true;
  for (const auto& p : pairs) {
    std::vector<cv::Point2f> pa, pb;
    const auto t0 = std::chrono::steady_clock::now();
    method->Match(p.a, p.b, &pa, &pb);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::vector<cv::Point2f> ka, kb;  // cached by Match: not timed twice
    has_keypoints = has_keypoints && method->ImageKeypoints(p.a, &ka) && method->ImageKeypoints(p.b, &kb);
    // COLMAP convention -> pixel centres at integers (the frame of H).
    for (auto* pts : {&pa, &pb, &ka, &kb}) {
      for (auto& q : *pts) q -= cv::Point2f(0.5f, 0.5f);
    }
    if (has_keypoints) repeatability += Repeatability(ka, kb, p.H, p.a.gray.size(), p.b.gray.size(), 3.0);
    m.mean_matches += pa.size();
    HomographyPairResult result;
    result.name = p.name;
    result.num_matches = static_cast<int>(pa.size());
    if (!pa.empty()) {
      std::vector<int> within(thresholds.size(), 0);
      for (size_t i = 0; i < pa.size(); ++i) {
        const cv::Vec3d g = p.H * cv::Vec3d(pa[i].x, pa[i].y, 1);
        const double e = std::hypot(g[0] / g[2] - pb[i].x, g[1] / g[2] - pb[i].y);
        for (size_t k = 0; k < thresholds.size(); ++k) within[k] += e < thresholds[k];
      }
      for (size_t k = 0; k < thresholds.size(); ++k)
        m.precision[thresholds[k]] += static_cast<double>(within[k]) / pa.size();
      result.precision_3 = static_cast<double>(within[2]) / pa.size();  // thresholds[2] == 3
    }
    cv::Mat H_est;
    if (pa.size() >= 4) H_est = cv::findHomography(pa, pb, cv::RANSAC, 3.0, cv::noArray(), 2000, 0.995);
    const double err = MeanCornerError(p.H, H_est, p.a.gray.size());
    result.corner_error = err;
    if (per_pair) per_pair->push_back(result);
    m.success_3 += err < 3;
    m.success_5 += err < 5;
    m.success_10 += err < 10;
  }
  if (m.num_pairs > 0) {
    m.success_3 /= m.num_pairs;
    m.success_5 /= m.num_pairs;
    m.success_10 /= m.num_pairs;
    for (auto& [t, v] : m.precision) v /= m.num_pairs;
    m.mean_matches /= m.num_pairs;
    m.seconds_per_pair = seconds / m.num_pairs;
    if (has_keypoints) m.repeatability_3 = repeatability / m.num_pairs;
  }
  return m;
}

}  // namespace superncn
