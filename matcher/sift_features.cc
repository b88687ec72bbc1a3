#include "matcher/sift_features.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <stdexcept>
#include <string>

#include "matcher/similarity.h"

namespace superncn {
namespace {

// [M, 128] bytes -> [M, 128] float rows of unit length (the bytes' rounding undone by renormalising).
torch::Tensor UnitRows(const std::vector<uint8_t>& bytes) {
  const int64_t m = static_cast<int64_t>(bytes.size() / kSiftDimension);
  const torch::Tensor t =
      torch::from_blob(const_cast<uint8_t*>(bytes.data()), {m, kSiftDimension}, torch::kUInt8).to(torch::kFloat);
  return torch::nn::functional::normalize(t, torch::nn::functional::NormalizeFuncOptions().dim(1));
}

}  // namespace

void ToRootSift(cv::Mat* descriptors) {
  if (descriptors->empty()) return;
  if (descriptors->type() != CV_32F) throw std::invalid_argument("ToRootSift needs CV_32F descriptors");
  for (int r = 0; r < descriptors->rows; ++r) {
    cv::Mat row = descriptors->row(r);
    const double l1 = cv::norm(row, cv::NORM_L1) + 1e-12;
    cv::sqrt(row / l1, row);
    row *= 512.0;
  }
}

SiftKeypoints DetectSift(const cv::Mat& gray, int max_features) {
  if (gray.empty() || gray.type() != CV_8UC1) throw std::invalid_argument("DetectSift needs an 8-bit gray image");
  if (max_features < 1) throw std::invalid_argument("DetectSift: max_features must be >= 1");
  const cv::Ptr<cv::SIFT> sift = cv::SIFT::create(max_features);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift->detectAndCompute(gray, cv::noArray(), keypoints, descriptors);
  // OpenCV keeps ties at the cut-off; COLMAP's max_num_features is a hard limit.
  if (static_cast<int>(keypoints.size()) > max_features) {
    std::vector<int> order(keypoints.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int x, int y) { return keypoints[x].response > keypoints[y].response; });
    order.resize(max_features);
    std::sort(order.begin(), order.end());
    std::vector<cv::KeyPoint> kept;
    cv::Mat kept_descriptors(max_features, descriptors.cols, descriptors.type());
    for (int i = 0; i < max_features; ++i) {
      kept.push_back(keypoints[order[i]]);
      descriptors.row(order[i]).copyTo(kept_descriptors.row(i));
    }
    keypoints = std::move(kept);
    descriptors = kept_descriptors;
  }
  ToRootSift(&descriptors);
  SiftKeypoints out;
  out.descriptors.resize(keypoints.size() * kSiftDimension);
  for (size_t i = 0; i < keypoints.size(); ++i) {
    out.xy.insert(out.xy.end(), {keypoints[i].pt.x, keypoints[i].pt.y});
    out.response.push_back(keypoints[i].response);
    const float* row = descriptors.ptr<float>(static_cast<int>(i));
    for (int j = 0; j < kSiftDimension; ++j) {
      out.descriptors[i * kSiftDimension + j] = static_cast<uint8_t>(std::clamp(std::lround(row[j]), 0L, 255L));
    }
  }
  return out;
}

std::vector<std::pair<uint32_t, uint32_t>> MatchSiftDescriptors(const std::vector<uint8_t>& a,
                                                                const std::vector<uint8_t>& b, float max_ratio,
                                                                std::vector<float>* scores) {
  if (a.size() % kSiftDimension != 0 || b.size() % kSiftDimension != 0) {
    throw std::invalid_argument("MatchSiftDescriptors: descriptors must be [N, 128] bytes");
  }
  if (!(max_ratio > 0 && max_ratio <= 1))
    throw std::invalid_argument("MatchSiftDescriptors: max_ratio must be in (0, 1]");
  std::vector<std::pair<uint32_t, uint32_t>> matches;
  const int64_t na = static_cast<int64_t>(a.size() / kSiftDimension),
                nb = static_cast<int64_t>(b.size() / kSiftDimension);
  if (na == 0 || nb < 2) return matches;
  torch::NoGradGuard no_grad;
  const torch::Tensor da = UnitRows(a), db_columns = AsColumns(UnitRows(b));
  // In blocks of a's rows, so that memory holds [block, Nb] similarities, not [Na, Nb] (8192^2 floats: 256 MB).
  constexpr int64_t kBlock = 1024;
  std::vector<int64_t> best_ab(na), best_ba(nb, -1);
  std::vector<float> best_ab_sim(na), second_ab_sim(na), best_ba_sim(nb, -2.0f);
  for (int64_t start = 0; start < na; start += kBlock) {
    const int64_t end = std::min(na, start + kBlock);
    const torch::Tensor sim = Similarities(da.slice(0, start, end), db_columns);  // [block, Nb]
    const auto [top_sim, top_idx] = sim.topk(2, 1);
    const auto ts = top_sim.accessor<float, 2>();
    const auto ti = top_idx.accessor<int64_t, 2>();
    for (int64_t i = 0; i < end - start; ++i) {
      best_ab[start + i] = ti[i][0];
      best_ab_sim[start + i] = ts[i][0];
      second_ab_sim[start + i] = ts[i][1];
    }
    const auto [col_sim, col_idx] = sim.max(0);
    const auto cs = col_sim.accessor<float, 1>();
    const auto ci = col_idx.accessor<int64_t, 1>();
    for (int64_t j = 0; j < nb; ++j) {
      if (cs[j] > best_ba_sim[j]) {
        best_ba_sim[j] = cs[j];
        best_ba[j] = start + ci[j];
      }
    }
  }
  // Unit vectors: squared distance = 2 - 2 x similarity.
  const float ratio2 = max_ratio * max_ratio;
  for (int64_t i = 0; i < na; ++i) {
    const int64_t j = best_ab[i];
    if (best_ba[j] != i) continue;
    const float d1 = std::max(0.0f, 2 - 2 * best_ab_sim[i]), d2 = std::max(0.0f, 2 - 2 * second_ab_sim[i]);
    if (!(d1 < ratio2 * d2)) continue;
    matches.emplace_back(static_cast<uint32_t>(i), static_cast<uint32_t>(j));
    if (scores) scores->push_back(best_ab_sim[i]);
  }
  return matches;
}

int FundamentalInliers(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b, double max_error) {
  if (a.size() != b.size()) throw std::invalid_argument("FundamentalInliers: one point in b per point in a");
  if (a.size() < 8) return 0;
  std::vector<uchar> inliers;
  const cv::Mat F = cv::findFundamentalMat(a, b, cv::USAC_DEFAULT, max_error, 0.999, 2000, inliers);
  return F.empty() ? 0 : cv::countNonZero(inliers);
}

}  // namespace superncn
