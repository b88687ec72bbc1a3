#include "refinement/featuremetric.h"

#include <ceres/cubic_interpolation.h>
#include <ceres/tiny_solver.h>
#include <ceres/tiny_solver_autodiff_function.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "refinement/half_precision.h"
#include "util/parallel.h"

namespace superncn {
namespace {

constexpr double kInside = 1e-3;

template <int C>
using FeatureGrid = ceres::Grid2D<float, C>;
template <int C>
using FeatureInterpolator = ceres::BiCubicInterpolator<FeatureGrid<C>>;

// The map coordinate of a network coordinate: map pixel u's centre is at network stride u + (stride - 1) / 2.
template <typename T>
T NetworkToMapCoordinate(int stride, const T& v) {
  return (v - 0.5 * (stride - 1)) / static_cast<double>(stride);
}

// Map coordinates (row, col) of network position (x, y).
template <typename T>
void NetworkToMap(int stride, const T& x, const T& y, T* row, T* col) {
  *col = NetworkToMapCoordinate(stride, x);
  *row = NetworkToMapCoordinate(stride, y);
}

// Whether a box of this half-width (network pixels) is one refinement takes.
bool IsRefinementMaxShift(double max_shift) { return max_shift > 0 && max_shift <= 16; }

// A keypoint's box along one axis: max_shift around `start`, inside the image (pixel edges at -0.5 and extent - 0.5,
// a hair inside so that COLMAP's bounds check holds after the conversion).
void BoxOf(double start, double extent, double max_shift, double* lower, double* upper) {
  *lower = std::max(start - max_shift, -0.5 + kInside);
  *upper = std::min(start + max_shift, extent - 0.5 - kInside);
}

// The map cells [first, last] along one axis that bicubic samples at network positions in [lower, upper] read.
void CellsRead(double lower, double upper, int stride, int* first, int* last) {
  *first = static_cast<int>(std::floor(NetworkToMapCoordinate(stride, lower))) - 1;
  *last = static_cast<int>(std::floor(NetworkToMapCoordinate(stride, upper))) + 2;
}

// Cells along each side of a window that covers every box of max_shift at `stride` (at most the map's).
int WindowCells(double max_shift, int stride, int map_cells) {
  return std::min(static_cast<int>(std::ceil(2 * max_shift / stride)) + 4, map_cells);
}

// Window k of `patches` as floats into `out`, and the grid over it in map cells.
template <int C>
FeatureGrid<C> WindowGrid(const KeypointPatches& patches, size_t k, std::vector<float>* out) {
  const size_t cells = static_cast<size_t>(patches.window_width) * patches.window_height * C;
  out->resize(cells);
  HalvesToFloats(patches.half_values.data() + k * cells, cells, out->data());
  const int col = patches.origins[2 * k], row = patches.origins[2 * k + 1];
  return FeatureGrid<C>(out->data(), row, row + patches.window_height, col, col + patches.window_width);
}

// residual = map(x, y) - reference, over the C channels.
template <int C>
class FeatureResidual {
 public:
  FeatureResidual(int stride, const FeatureInterpolator<C>& interpolator, const float* reference)
      : stride_(stride), interpolator_(interpolator), reference_(reference) {}
  template <typename T>
  bool operator()(const T* xy, T* residual) const {
    T row, col;
    NetworkToMap(stride_, xy[0], xy[1], &row, &col);
    interpolator_.Evaluate(row, col, residual);
    for (int c = 0; c < C; ++c) residual[c] -= T(static_cast<double>(reference_[c]));
    return true;
  }

 private:
  int stride_;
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

// Bicubic sample of `grid` (map cells) at network position (x, y) of a map of `stride`.
template <int C>
std::vector<float> SampleGrid(const FeatureGrid<C>& grid, int stride, double x, double y) {
  const FeatureInterpolator<C> interpolator(grid);
  double row, col;
  NetworkToMap(stride, x, y, &row, &col);
  double f[C];
  interpolator.Evaluate(row, col, f);
  return std::vector<float>(f, f + C);
}

template <int C>
std::vector<float> SampleFeatureOf(const DenseFeatureMap& map, double x, double y) {
  return SampleGrid<C>(FeatureGrid<C>(map.data.data(), 0, map.height, 0, map.width), map.stride, x, y);
}

template <int C>
std::vector<float> SamplePatchFeatureOf(const KeypointPatches& patches, size_t k, double x, double y) {
  std::vector<float> window;
  return SampleGrid<C>(WindowGrid<C>(patches, k, &window), patches.stride, x, y);
}

template <int C>
std::vector<float> RefineOf(const KeypointPatches& patches, const std::vector<float>& xy,
                            const std::vector<float>& references, const FeaturemetricOptions& options) {
  std::vector<float> refined = xy;
  const size_t n = xy.size() / 2;
  const double extent[2] = {static_cast<double>(patches.map_width) * patches.stride,
                            static_cast<double>(patches.map_height) * patches.stride};
  const int map_cells[2] = {patches.map_width, patches.map_height};
  const int window_cells[2] = {patches.window_width, patches.window_height};
  // Keypoints are independent problems of 2 parameters: ceres::TinySolver (Levenberg-Marquardt on fixed-size
  // matrices, no allocation per problem).
  const auto solve = [&](int64_t begin, int64_t end) {
    using Function = ceres::TinySolverAutoDiffFunction<RobustBoxedFeatureResidual<C>, C, 2>;
    ceres::TinySolver<Function> solver;
    solver.options.max_num_iterations = options.max_iterations + 1;  // its count includes the first evaluation
    std::vector<float> window;
    for (int64_t k = begin; k < end; ++k) {
      double lower[2], upper[2];
      for (int axis = 0; axis < 2; ++axis) {
        BoxOf(xy[2 * k + axis], extent[axis], options.max_shift, &lower[axis], &upper[axis]);
        // The window must hold every cell the solve reads, or it would read its clamped edge instead of the map.
        int first, last;
        CellsRead(lower[axis], upper[axis], patches.stride, &first, &last);
        const int origin = patches.origins[2 * k + axis];
        if (std::max(first, 0) < origin || std::min(last, map_cells[axis] - 1) >= origin + window_cells[axis]) {
          throw std::invalid_argument("AdjustTowardsReferences: keypoint " + std::to_string(k) +
                                      "'s window does not cover its box (cut at another position or max_shift)");
        }
      }
      const FeatureGrid<C> grid = WindowGrid<C>(patches, static_cast<size_t>(k), &window);
      const FeatureInterpolator<C> interpolator(grid);
      const FeatureResidual<C> residual(patches.stride, interpolator, &references[k * C]);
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
  if (!IsRefinementMaxShift(max_shift))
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

bool KeypointPatches::Cover(int refinement_stride, double refinement_max_shift) const {
  return !empty() && stride == refinement_stride && refinement_max_shift <= max_shift;
}

void KeypointPatches::Check(const std::string& where, size_t num_keypoints) const {
  if (empty() && origins.empty() && half_values.empty()) return;
  auto fail = [&](const std::string& what) { throw std::invalid_argument(where + ": keypoint windows " + what); };
  if (!IsRefinementStride(stride)) fail("at stride " + std::to_string(stride) + ", refinement takes 1, 2, 4 or 8");
  if (!IsRefinementChannelCount(channels)) fail("of " + std::to_string(channels) + " channels");
  if (!IsRefinementMaxShift(max_shift)) fail("cover a max_shift of " + std::to_string(max_shift));
  if (map_width < 1 || map_height < 1 || window_width < 1 || window_height < 1 || window_width > map_width ||
      window_height > map_height) {
    fail("of " + std::to_string(window_width) + "x" + std::to_string(window_height) + " cells over a map of " +
         std::to_string(map_width) + "x" + std::to_string(map_height));
  }
  const size_t per_window = static_cast<size_t>(window_width) * window_height * channels;
  if (origins.size() != 2 * num_keypoints || half_values.size() != num_keypoints * per_window) {
    fail("hold " + std::to_string(origins.size() / 2) + " origins and " + std::to_string(half_values.size()) +
         " values for " + std::to_string(num_keypoints) + " keypoints");
  }
  for (size_t k = 0; k < num_keypoints; ++k) {
    const int32_t col = origins[2 * k], row = origins[2 * k + 1];
    if (col < 0 || row < 0 || col + window_width > map_width || row + window_height > map_height) {
      fail(std::to_string(k) + " at cell (" + std::to_string(col) + ", " + std::to_string(row) + ") leaves the map");
    }
  }
}

void RoundToHalfPrecision(DenseFeatureMap* map) {
  constexpr size_t kBlock = 4096;
  uint16_t halves[kBlock];
  for (size_t begin = 0; begin < map->data.size(); begin += kBlock) {
    const size_t n = std::min(kBlock, map->data.size() - begin);
    FloatsToHalves(map->data.data() + begin, n, halves);
    HalvesToFloats(halves, n, map->data.data() + begin);
  }
}

KeypointPatches CutKeypointPatches(const DenseFeatureMap& map, const std::vector<float>& xy, double max_shift) {
  map.Check("CutKeypointPatches");
  if (xy.size() % 2 != 0) throw std::invalid_argument("CutKeypointPatches: an odd number of coordinates");
  if (!IsRefinementMaxShift(max_shift)) throw std::invalid_argument("CutKeypointPatches: max_shift out of (0, 16]");
  KeypointPatches out;
  out.stride = map.stride;
  out.channels = map.channels;
  out.max_shift = max_shift;
  out.map_width = map.width;
  out.map_height = map.height;
  out.window_width = WindowCells(max_shift, map.stride, map.width);
  out.window_height = WindowCells(max_shift, map.stride, map.height);
  const size_t n = xy.size() / 2, c = map.channels;
  out.origins.resize(2 * n);
  out.half_values.resize(n * out.window_width * out.window_height * c);
  const double extent[2] = {static_cast<double>(map.width) * map.stride, static_cast<double>(map.height) * map.stride};
  const int map_cells[2] = {map.width, map.height}, window_cells[2] = {out.window_width, out.window_height};
  uint16_t* to = out.half_values.data();
  for (size_t k = 0; k < n; ++k) {
    for (int axis = 0; axis < 2; ++axis) {
      double lower, upper;
      BoxOf(xy[2 * k + axis], extent[axis], max_shift, &lower, &upper);
      int first, last;
      CellsRead(lower, upper, map.stride, &first, &last);
      out.origins[2 * k + axis] = std::clamp(first, 0, map_cells[axis] - window_cells[axis]);
    }
    const int col = out.origins[2 * k], row = out.origins[2 * k + 1];
    for (int r = row; r < row + out.window_height; ++r) {
      const float* from = map.data.data() + (static_cast<size_t>(r) * map.width + col) * c;
      FloatsToHalves(from, out.window_width * c, to);
      to += out.window_width * c;
    }
  }
  return out;
}

KeypointPatches SelectKeypointPatches(const KeypointPatches& patches, const std::vector<int>& keypoints) {
  KeypointPatches out = patches;
  out.origins.clear();
  out.half_values.clear();
  const size_t per_window = static_cast<size_t>(patches.window_width) * patches.window_height * patches.channels;
  out.origins.reserve(2 * keypoints.size());
  out.half_values.reserve(keypoints.size() * per_window);
  for (const int k : keypoints) {
    if (k < 0 || static_cast<size_t>(k) >= patches.size()) {
      throw std::out_of_range("SelectKeypointPatches: keypoint " + std::to_string(k) + " of " +
                              std::to_string(patches.size()));
    }
    out.origins.insert(out.origins.end(), patches.origins.begin() + 2 * k, patches.origins.begin() + 2 * k + 2);
    const auto begin = patches.half_values.begin() + static_cast<size_t>(k) * per_window;
    out.half_values.insert(out.half_values.end(), begin, begin + per_window);
  }
  return out;
}

std::vector<float> SamplePatchFeature(const KeypointPatches& patches, size_t k, double x, double y) {
  if (k >= patches.size()) {
    throw std::out_of_range("SamplePatchFeature: window " + std::to_string(k) + " of " +
                            std::to_string(patches.size()));
  }
  switch (patches.channels) {
    case 32:
      return SamplePatchFeatureOf<32>(patches, k, x, y);
    case 64:
      return SamplePatchFeatureOf<64>(patches, k, x, y);
    case 128:
      return SamplePatchFeatureOf<128>(patches, k, x, y);
    default:
      throw std::invalid_argument("SamplePatchFeature: windows of " + std::to_string(patches.channels) + " channels");
  }
}

KeypointFeatures SampleKeypointFeatures(const KeypointPatches& patches, const std::vector<float>& xy) {
  patches.Check("SampleKeypointFeatures", xy.size() / 2);
  if (patches.empty() || xy.size() % 2 != 0) {
    throw std::invalid_argument("SampleKeypointFeatures: no windows, or an odd number of coordinates");
  }
  KeypointFeatures out;
  out.stride = patches.stride;
  out.channels = patches.channels;
  out.values.reserve(xy.size() / 2 * patches.channels);
  for (size_t k = 0; k < xy.size() / 2; ++k) {
    const std::vector<float> f = SamplePatchFeature(patches, k, xy[2 * k], xy[2 * k + 1]);
    out.values.insert(out.values.end(), f.begin(), f.end());
  }
  return out;
}

std::vector<float> AdjustTowardsReferences(const DenseFeatureMap& map, const std::vector<float>& xy,
                                           const std::vector<float>& references, const FeaturemetricOptions& options) {
  map.Check("AdjustTowardsReferences");
  options.Check();
  return AdjustTowardsReferences(CutKeypointPatches(map, xy, options.max_shift), xy, references, options);
}

std::vector<float> AdjustTowardsReferences(const KeypointPatches& patches, const std::vector<float>& xy,
                                           const std::vector<float>& references, const FeaturemetricOptions& options) {
  options.Check();
  if (xy.size() % 2 != 0) throw std::invalid_argument("AdjustTowardsReferences: an odd number of coordinates");
  patches.Check("AdjustTowardsReferences", xy.size() / 2);
  if (patches.empty()) throw std::invalid_argument("AdjustTowardsReferences: no windows");
  if (options.max_shift > patches.max_shift) {
    throw std::invalid_argument("AdjustTowardsReferences: windows cut for max_shift " +
                                std::to_string(patches.max_shift) + ", asked for " + std::to_string(options.max_shift));
  }
  const size_t c = patches.channels;
  if (references.size() != xy.size() / 2 * c) {
    throw std::invalid_argument("AdjustTowardsReferences: " + std::to_string(xy.size()) + " coordinates and " +
                                std::to_string(references.size()) + " reference values do not match [N, 2] and [N, " +
                                std::to_string(c) + "]");
  }
  switch (patches.channels) {
    case 32:
      return RefineOf<32>(patches, xy, references, options);
    case 64:
      return RefineOf<64>(patches, xy, references, options);
    default:
      return RefineOf<128>(patches, xy, references, options);
  }
}

}  // namespace superncn
