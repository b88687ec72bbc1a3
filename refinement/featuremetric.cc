#include "refinement/featuremetric.h"

#include <ceres/cubic_interpolation.h>
#include <ceres/tiny_solver.h>
#include <ceres/tiny_solver_autodiff_function.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "util/parallel.h"

namespace superncn {
namespace {

constexpr double kInside = 1e-3;

template <int C>
using FeatureGrid = ceres::Grid2D<float, C>;
template <int C>
using FeatureInterpolator = ceres::BiCubicInterpolator<FeatureGrid<C>>;

// Map coordinates of a network position: map pixel u's centre is at network stride u + (stride - 1) / 2.
template <typename T>
void NetworkToMap(const DenseFeatureMap& map, const T& x, const T& y, T* row, T* col) {
  const double offset = 0.5 * (map.stride - 1);
  *col = (x - offset) / static_cast<double>(map.stride);
  *row = (y - offset) / static_cast<double>(map.stride);
}

// residual = map(x, y) - reference, over the C channels.
template <int C>
class FeatureResidual {
 public:
  FeatureResidual(const DenseFeatureMap& map, const FeatureInterpolator<C>& interpolator, const float* reference)
      : map_(map), interpolator_(interpolator), reference_(reference) {}
  template <typename T>
  bool operator()(const T* xy, T* residual) const {
    T row, col;
    NetworkToMap(map_, xy[0], xy[1], &row, &col);
    interpolator_.Evaluate(row, col, residual);
    for (int c = 0; c < C; ++c) residual[c] -= T(static_cast<double>(reference_[c]));
    return true;
  }

 private:
  const DenseFeatureMap& map_;
  const FeatureInterpolator<C>& interpolator_;
  const float* reference_;
};

// The same residual inside the keypoint's box (a point outside it is evaluated at its projection, so the solver
// sees a flat cost there) and scaled so that its squared norm is the Cauchy-robust rho(|r|^2): one residual block,
// so this is the robust cost itself, as a plain least-squares problem for ceres::TinySolver.
template <int C>
class RobustBoxedFeatureResidual {
 public:
  enum { NUM_RESIDUALS = C, NUM_PARAMETERS = 2 };
  RobustBoxedFeatureResidual(const FeatureResidual<C>& residual, const double* lower, const double* upper,
                             double loss_scale)
      : residual_(residual), lower_(lower), upper_(upper), b_(loss_scale * loss_scale) {}
  template <typename T>
  bool operator()(const T* xy, T* residual) const {
    T inside[2];
    for (int axis = 0; axis < 2; ++axis) inside[axis] = std::clamp(xy[axis], T(lower_[axis]), T(upper_[axis]));
    residual_(inside, residual);
    T squared(0.0);
    for (int c = 0; c < C; ++c) squared += residual[c] * residual[c];
    // ceres::CauchyLoss(a): rho(s) = b log(1 + s / b) with b = a^2; the scale sqrt(rho(s) / s) tends to 1 at 0.
    if (squared < T(1e-12)) return true;
    const T scale = sqrt(T(b_) * log(T(1.0) + squared / T(b_)) / squared);
    for (int c = 0; c < C; ++c) residual[c] *= scale;
    return true;
  }

 private:
  const FeatureResidual<C>& residual_;
  const double* lower_;
  const double* upper_;
  double b_;
};

template <int C>
std::vector<float> SampleFeatureOf(const DenseFeatureMap& map, double x, double y) {
  const FeatureGrid<C> grid(map.data.data(), 0, map.height, 0, map.width);
  const FeatureInterpolator<C> interpolator(grid);
  double row, col;
  NetworkToMap(map, x, y, &row, &col);
  double f[C];
  interpolator.Evaluate(row, col, f);
  return std::vector<float>(f, f + C);
}

template <int C>
std::vector<float> RefineOf(const DenseFeatureMap& map, const std::vector<float>& xy,
                            const std::vector<float>& references, const FeaturemetricOptions& options) {
  const FeatureGrid<C> grid(map.data.data(), 0, map.height, 0, map.width);
  const FeatureInterpolator<C> interpolator(grid);
  std::vector<float> refined = xy;
  const size_t n = xy.size() / 2;
  const double extent[2] = {static_cast<double>(map.width) * map.stride, static_cast<double>(map.height) * map.stride};
  // Keypoints are independent problems of 2 parameters: ceres::TinySolver (Levenberg-Marquardt on fixed-size
  // matrices, no allocation per problem).
  const auto solve = [&](int64_t begin, int64_t end) {
    using Function = ceres::TinySolverAutoDiffFunction<RobustBoxedFeatureResidual<C>, C, 2>;
    ceres::TinySolver<Function> solver;
    solver.options.max_num_iterations = options.max_iterations + 1;  // its count includes the first evaluation
    for (int64_t k = begin; k < end; ++k) {
      // The box: max_shift around the start, inside the image (pixel edges at -0.5 and size - 0.5, a hair inside
      // so that COLMAP's bounds check holds after the conversion).
      double lower[2], upper[2];
      for (int axis = 0; axis < 2; ++axis) {
        lower[axis] = std::max(xy[2 * k + axis] - options.max_shift, -0.5 + kInside);
        upper[axis] = std::min(xy[2 * k + axis] + options.max_shift, extent[axis] - 0.5 - kInside);
      }
      const FeatureResidual<C> residual(map, interpolator, &references[k * C]);
      const RobustBoxedFeatureResidual<C> robust(residual, lower, upper, options.loss_scale);
      Eigen::Vector2d p(xy[2 * k], xy[2 * k + 1]);
      const Function function(robust);
      solver.Solve(function, &p);
      if (!std::isfinite(p[0]) || !std::isfinite(p[1])) continue;
      refined[2 * k] = static_cast<float>(std::clamp(p[0], lower[0], upper[0]));
      refined[2 * k + 1] = static_cast<float>(std::clamp(p[1], lower[1], upper[1]));
    }
  };
  ParallelFor(static_cast<int64_t>(n), ResolveThreads(options.num_threads), 64, solve);
  return refined;
}

}  // namespace

bool IsRefinementChannelCount(int channels) { return channels == 32 || channels == 64 || channels == 128; }

bool IsRefinementStride(int stride) { return stride == 1 || stride == 2 || stride == 4 || stride == 8; }

void DenseFeatureMap::Check(const std::string& where) const {
  if (!IsRefinementChannelCount(channels)) {
    throw std::invalid_argument(where + ": feature map has " + std::to_string(channels) +
                                " channels, refinement takes 32, 64 or 128");
  }
  if (height < 1 || width < 1 || stride < 1) throw std::invalid_argument(where + ": empty feature map or stride < 1");
  if (data.size() != static_cast<size_t>(height) * width * channels) {
    throw std::invalid_argument(where + ": feature map holds " + std::to_string(data.size()) + " values, expected " +
                                std::to_string(static_cast<size_t>(height) * width * channels));
  }
}

void FeaturemetricOptions::Check() const {
  if (!(max_shift > 0 && max_shift <= 16))
    throw std::invalid_argument("FeaturemetricOptions::max_shift must be in (0, 16]");
  if (!(loss_scale > 0)) throw std::invalid_argument("FeaturemetricOptions::loss_scale must be > 0");
  if (num_threads != kAllCores && (num_threads < 1 || num_threads > 256))
    throw std::invalid_argument("FeaturemetricOptions::num_threads must be -1 (all cores) or in [1, 256]");
  if (max_iterations < 1 || max_iterations > 1000) {
    throw std::invalid_argument("FeaturemetricOptions::max_iterations must be in [1, 1000]");
  }
}

std::vector<float> SampleFeature(const DenseFeatureMap& map, double x, double y) {
  map.Check("SampleFeature");
  switch (map.channels) {
    case 32:
      return SampleFeatureOf<32>(map, x, y);
    case 64:
      return SampleFeatureOf<64>(map, x, y);
    default:
      return SampleFeatureOf<128>(map, x, y);
  }
}

void KeypointFeatures::Check(const std::string& where, size_t num_keypoints) const {
  if (empty() && values.empty()) return;
  if (!IsRefinementStride(stride)) {
    throw std::invalid_argument(where + ": keypoint features at stride " + std::to_string(stride) +
                                ", refinement takes 1, 2, 4 or 8");
  }
  if (!IsRefinementChannelCount(channels) || values.size() != num_keypoints * channels) {
    throw std::invalid_argument(where + ": " + std::to_string(values.size()) + " keypoint feature values of " +
                                std::to_string(channels) + " channels for " + std::to_string(num_keypoints) +
                                " keypoints");
  }
}

KeypointFeatures SampleKeypointFeatures(const DenseFeatureMap& map, const std::vector<float>& xy) {
  map.Check("SampleKeypointFeatures");
  if (xy.size() % 2 != 0) throw std::invalid_argument("SampleKeypointFeatures: an odd number of coordinates");
  KeypointFeatures out;
  out.stride = map.stride;
  out.channels = map.channels;
  out.values.reserve(xy.size() / 2 * map.channels);
  for (size_t k = 0; k + 1 < xy.size(); k += 2) {
    const std::vector<float> f = SampleFeature(map, xy[k], xy[k + 1]);
    out.values.insert(out.values.end(), f.begin(), f.end());
  }
  return out;
}

void MovedKeypointFeatures::Check(const std::string& where, size_t num_keypoints) const {
  if (!recorded()) return;
  if (!IsRefinementStride(stride)) {
    throw std::invalid_argument(where + ": moved keypoints' features at stride " + std::to_string(stride) +
                                ", refinement takes 1, 2, 4 or 8");
  }
  if (!keypoints.empty() && !IsRefinementChannelCount(channels)) {
    throw std::invalid_argument(where + ": moved keypoints' features of " + std::to_string(channels) + " channels");
  }
  if (values.size() != keypoints.size() * channels) {
    throw std::invalid_argument(where + ": " + std::to_string(values.size()) + " feature values for " +
                                std::to_string(keypoints.size()) + " moved keypoints of " + std::to_string(channels) +
                                " channels");
  }
  for (size_t k = 0; k < keypoints.size(); ++k) {
    if (keypoints[k] >= num_keypoints || (k > 0 && keypoints[k] <= keypoints[k - 1])) {
      throw std::invalid_argument(where + ": moved keypoint " + std::to_string(keypoints[k]) +
                                  " is not ascending below the " + std::to_string(num_keypoints) + " keypoints");
    }
  }
}

KeypointFeatures ApplyMovedKeypointFeatures(KeypointFeatures at_extraction, const MovedKeypointFeatures& moved) {
  if (at_extraction.empty() || !moved.recorded() || at_extraction.stride != moved.stride) return {};
  const size_t c = at_extraction.channels;
  if (c == 0 || at_extraction.values.size() % c != 0) {
    throw std::invalid_argument("ApplyMovedKeypointFeatures: " + std::to_string(at_extraction.values.size()) +
                                " keypoint feature values of " + std::to_string(c) + " channels");
  }
  moved.Check("ApplyMovedKeypointFeatures", at_extraction.values.size() / c);
  if (!moved.keypoints.empty() && static_cast<size_t>(moved.channels) != c) return {};
  for (size_t k = 0; k < moved.keypoints.size(); ++k) {
    std::copy(moved.values.begin() + k * c, moved.values.begin() + (k + 1) * c,
              at_extraction.values.begin() + static_cast<size_t>(moved.keypoints[k]) * c);
  }
  return at_extraction;
}

std::vector<float> AdjustTowardsReferences(const DenseFeatureMap& map, const std::vector<float>& xy,
                                           const std::vector<float>& references, const FeaturemetricOptions& options) {
  map.Check("AdjustTowardsReferences");
  options.Check();
  const size_t c = map.channels;
  if (xy.size() % 2 != 0 || references.size() != xy.size() / 2 * c) {
    throw std::invalid_argument("AdjustTowardsReferences: " + std::to_string(xy.size()) + " coordinates and " +
                                std::to_string(references.size()) + " reference values do not match [N, 2] and [N, " +
                                std::to_string(c) + "]");
  }
  switch (map.channels) {
    case 32:
      return RefineOf<32>(map, xy, references, options);
    case 64:
      return RefineOf<64>(map, xy, references, options);
    default:
      return RefineOf<128>(map, xy, references, options);
  }
}

}  // namespace superncn
