#include "bench/classical_features.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/features2d.hpp>
#include <stdexcept>

#include "bench/gms.h"
#include "matcher/sift_features.h"

namespace superncn {
namespace {

// Keeps, for every keypoint of b, only its best match (ratio test alone can map two keypoints of a onto one of b).
FeatureMatches OneToOne(const std::vector<cv::DMatch>& matches) {
  std::map<int, cv::DMatch> best;
  for (const auto& m : matches) {
    auto it = best.find(m.trainIdx);
    if (it == best.end() || m.distance < it->second.distance) best[m.trainIdx] = m;
  }
  FeatureMatches out;
  for (const auto& [train, m] : best) out.push_back({static_cast<uint32_t>(m.queryIdx), static_cast<uint32_t>(train)});
  std::sort(out.begin(), out.end(), [](const FeatureMatch& x, const FeatureMatch& y) { return x.idx1 < y.idx1; });
  return out;
}

}  // namespace

ClassicalMethod ClassicalMethodFromName(const std::string& name) {
  if (name == "sift") return ClassicalMethod::kSift;
  if (name == "akaze") return ClassicalMethod::kAkaze;
  if (name == "orb_gms") return ClassicalMethod::kOrbGms;
  throw std::invalid_argument("unknown classical method '" + name + "' (sift, akaze, orb_gms)");
}

std::string ClassicalMethodName(ClassicalMethod method) {
  switch (method) {
    case ClassicalMethod::kSift:
      return "sift";
    case ClassicalMethod::kAkaze:
      return "akaze";
    case ClassicalMethod::kOrbGms:
      return "orb_gms";
  }
  return "?";
}

void ClassicalOptions::Check() const {
  if (max_keypoints < 0) throw std::invalid_argument("ClassicalOptions::max_keypoints must be >= 0");
  if (!(ratio > 0 && ratio <= 1)) throw std::invalid_argument("ClassicalOptions::ratio must be in (0, 1]");
}

ClassicalFeatures DetectClassical(const cv::Mat& gray, const ClassicalOptions& options) {
  options.Check();
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("DetectClassical needs an 8-bit gray image");
  const int n = options.EffectiveMaxKeypoints();
  ClassicalFeatures f;
  f.image_size = gray.size();
  cv::Ptr<cv::Feature2D> detector;
  switch (options.method) {
    case ClassicalMethod::kSift:
      detector = cv::SIFT::create(n);
      break;
    case ClassicalMethod::kAkaze:
      detector = cv::AKAZE::create();
      break;
    case ClassicalMethod::kOrbGms: {
      auto orb = cv::ORB::create(n);
      orb->setFastThreshold(0);  // as in the GMS paper: many keypoints even in flat regions
      detector = orb;
      break;
    }
  }
  detector->detect(gray, f.keypoints);
  // Strongest n (SIFT already limits itself; AKAZE does not).
  if (static_cast<int>(f.keypoints.size()) > n) {
    std::stable_sort(f.keypoints.begin(), f.keypoints.end(),
                     [](const cv::KeyPoint& a, const cv::KeyPoint& b) { return a.response > b.response; });
    f.keypoints.resize(n);
  }
  detector->compute(gray, f.keypoints, f.descriptors);
  if (options.method == ClassicalMethod::kSift && !f.descriptors.empty()) {
    ToRootSift(&f.descriptors);  // matches markedly better than raw SIFT at no cost
  }
  return f;
}

FeatureMatches MatchClassical(const ClassicalFeatures& a, const ClassicalFeatures& b, const ClassicalOptions& options) {
  if (a.keypoints.empty() || b.keypoints.empty()) return {};
  const bool binary = a.descriptors.type() == CV_8U;
  cv::BFMatcher matcher(binary ? cv::NORM_HAMMING : cv::NORM_L2);
  if (options.method == ClassicalMethod::kOrbGms) {
    std::vector<cv::DMatch> raw, gms;
    matcher.match(a.descriptors, b.descriptors, raw);
    for (int i : FilterMatchesGms(a.image_size, b.image_size, a.keypoints, b.keypoints, raw, GmsOptions{})) {
      gms.push_back(raw[i]);
    }
    return OneToOne(gms);
  }
  std::vector<std::vector<cv::DMatch>> knn;
  matcher.knnMatch(a.descriptors, b.descriptors, knn, 2);
  // Ratio test, then mutual nearest neighbours (COLMAP's cross_check): a's best in b must have a as its best in a.
  std::vector<cv::DMatch> back;
  matcher.match(b.descriptors, a.descriptors, back);
  std::vector<cv::DMatch> good;
  for (const auto& k : knn) {
    if (k.size() == 2 && k[0].distance < options.ratio * k[1].distance &&
        back[k[0].trainIdx].trainIdx == k[0].queryIdx) {
      good.push_back(k[0]);
    }
  }
  return OneToOne(good);
}

Keypoints ToColmapKeypoints(const ClassicalFeatures& f) {
  Keypoints kp;
  kp.cols = 4;
  for (const auto& k : f.keypoints) {
    kp.data.insert(kp.data.end(),
                   {k.pt.x + 0.5f, k.pt.y + 0.5f, k.size / 2.0f, static_cast<float>(k.angle * M_PI / 180.0)});
  }
  return kp;
}

Descriptors ToColmapDescriptors(const ClassicalFeatures& f) {
  Descriptors d;
  d.rows = f.descriptors.rows;
  d.cols = f.descriptors.cols;
  d.data_u8.resize(static_cast<size_t>(d.rows) * d.cols);
  for (int r = 0; r < d.rows; ++r) {
    for (int c = 0; c < d.cols; ++c) {
      const double v = f.descriptors.type() == CV_8U ? f.descriptors.at<uint8_t>(r, c) : f.descriptors.at<float>(r, c);
      d.data_u8[static_cast<size_t>(r) * d.cols + c] = static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return d;
}

}  // namespace superncn
