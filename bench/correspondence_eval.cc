#include "bench/correspondence_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <stdexcept>

#include "bench/data_lines.h"
#include "bench/homography_eval.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;

const char kCorrSuffix[] = "_corr.txt";

CorrespondencePair LoadPair(const fs::path& subset_dir, const std::string& name) {
  CorrespondencePair p;
  p.subset = subset_dir.filename().string();
  p.name = name;
  p.path_a = (subset_dir / (name + "A.jpg")).string();
  p.path_b = (subset_dir / (name + "B.jpg")).string();
  for (const std::string& path : {p.path_a, p.path_b}) {
    if (!fs::is_regular_file(path)) throw std::runtime_error(path + ": missing image of pair " + name);
  }
  ForEachDataLine((subset_dir / (name + kCorrSuffix)).string(),
                  [&](std::istringstream& fields, const std::string& where) {
                    double xa, ya, xb, yb;
                    if (!(fields >> xa >> ya >> xb >> yb) || !std::isfinite(xa + ya + xb + yb)) {
                      throw std::runtime_error(where + ": expected four finite numbers xA yA xB yB");
                    }
                    p.gt_a.emplace_back(xa, ya);
                    p.gt_b.emplace_back(xb, yb);
                  });
  if (p.gt_a.empty()) throw std::runtime_error((subset_dir / (name + kCorrSuffix)).string() + ": no correspondences");
  return p;
}

}  // namespace

std::vector<CorrespondencePair> LoadCorrespondencePairs(const std::string& dir) {
  std::vector<CorrespondencePair> pairs;
  for (const char* subset : {"fundamental", "homography"}) {
    const fs::path subset_dir = fs::path(dir) / subset;
    if (!fs::is_directory(subset_dir)) continue;
    std::vector<std::string> names;
    for (const auto& entry : fs::directory_iterator(subset_dir)) {
      const std::string file = entry.path().filename().string();
      const size_t n = file.size(), k = sizeof(kCorrSuffix) - 1;
      if (n > k && file.compare(n - k, k, kCorrSuffix) == 0) names.push_back(file.substr(0, n - k));
    }
    std::sort(names.begin(), names.end());
    for (const auto& name : names) pairs.push_back(LoadPair(subset_dir, name));
  }
  if (pairs.empty()) throw std::runtime_error(dir + ": no fundamental/ or homography/ pairs with <name>_corr.txt");
  return pairs;
}

std::vector<double> SymmetricEpipolarDistances(const cv::Matx33d& F, const std::vector<cv::Point2d>& points_a,
                                               const std::vector<cv::Point2d>& points_b) {
  if (points_a.size() != points_b.size()) {
    throw std::invalid_argument("SymmetricEpipolarDistances: point lists differ in length");
  }
  std::vector<double> d(points_a.size());
  for (size_t i = 0; i < points_a.size(); ++i) {
    const cv::Vec3d xa(points_a[i].x, points_a[i].y, 1), xb(points_b[i].x, points_b[i].y, 1);
    const cv::Vec3d line_b = F * xa, line_a = F.t() * xb;
    const double residual = std::abs(xb.dot(line_b));
    const double db = residual / std::max(std::hypot(line_b[0], line_b[1]), 1e-12);
    const double da = residual / std::max(std::hypot(line_a[0], line_a[1]), 1e-12);
    d[i] = (da + db) / 2;
  }
  return d;
}

CorrespondenceScore ScoreCorrespondences(const CorrespondencePair& pair, const std::vector<cv::Point2d>& matches_a,
                                         const std::vector<cv::Point2d>& matches_b) {
  CorrespondenceScore s;
  s.recall.assign(kCorrespondenceThresholds.size(), 0.0);
  s.num_matches = static_cast<int>(matches_a.size());
  if (s.num_matches < kMinFundamentalMatches) return s;
  cv::Mat inlier_mask;
  const cv::Mat F = cv::findFundamentalMat(matches_a, matches_b, cv::USAC_MAGSAC, 1.5, 0.9999, 20000, inlier_mask);
  if (F.rows != 3 || F.cols != 3) return s;  // no estimate (or several: OpenCV stacks 7-point solutions)
  s.num_inliers = cv::countNonZero(inlier_mask);
  const std::vector<double> d = SymmetricEpipolarDistances(cv::Matx33d(F), pair.gt_a, pair.gt_b);
  for (size_t t = 0; t < kCorrespondenceThresholds.size(); ++t) {
    const auto within = std::count_if(d.begin(), d.end(), [&](double x) { return x < kCorrespondenceThresholds[t]; });
    s.recall[t] = static_cast<double>(within) / d.size();
  }
  return s;
}

std::vector<CorrespondenceScore> RunCorrespondencePairs(const std::vector<CorrespondencePair>& pairs,
                                                        const std::string& set_id, int max_image_size,
                                                        EvalMethod* method) {
  ScaledViewCache views(max_image_size);
  std::vector<ViewPair> view_pairs;
  for (const auto& p : pairs) view_pairs.emplace_back(&views.Load(p.path_a).view, &views.Load(p.path_b).view);
  method->Prepare(set_id, view_pairs);
  std::vector<CorrespondenceScore> scores;
  for (const auto& p : pairs) {
    const ScaledView& va = views.Load(p.path_a);
    const ScaledView& vb = views.Load(p.path_b);
    std::vector<cv::Point2f> ma, mb;
    method->Match(va.view, vb.view, &ma, &mb);
    scores.push_back(ScoreCorrespondences(p, ScaledViewCache::ToStoredPixelCentres(va, ma),
                                          ScaledViewCache::ToStoredPixelCentres(vb, mb)));
  }
  return scores;
}

CorrespondenceSummary SummariseCorrespondences(const std::vector<CorrespondenceScore>& scores) {
  CorrespondenceSummary s;
  s.num_pairs = static_cast<int>(scores.size());
  s.mean_recall.assign(kCorrespondenceThresholds.size(), 0.0);
  if (scores.empty()) return s;
  const size_t at_10 = std::find(kCorrespondenceThresholds.begin(), kCorrespondenceThresholds.end(), 10.0) -
                       kCorrespondenceThresholds.begin();
  for (const auto& score : scores) {
    for (size_t t = 0; t < s.mean_recall.size(); ++t) s.mean_recall[t] += score.recall[t] / scores.size();
    s.mean_matches += static_cast<double>(score.num_matches) / scores.size();
    s.pairs_below_half += score.recall[at_10] < 0.5;
  }
  return s;
}

}  // namespace superncn
