// Test fixture of the refinement tests: a smooth field of unit features whose translated maps are known exactly.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "refinement/featuremetric.h"

namespace superncn {
namespace testing {

// A smooth random field of unit features: channel c is sin(a_c x + b_c y + phase_c) of the network position, so a
// map of it translated by t is the same field sampled at x + t.
class SmoothField {
 public:
  static constexpr int kChannels = 128;
  explicit SmoothField(unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> frequency(-0.12, 0.12), phase(0, 6.28);
    for (int c = 0; c < kChannels; ++c) waves_.push_back({frequency(rng), frequency(rng), phase(rng)});
  }
  DenseFeatureMap Map(int width, int height, int stride, double tx, double ty) const {
    DenseFeatureMap map;
    map.channels = kChannels;
    map.width = width;
    map.height = height;
    map.stride = stride;
    for (int v = 0; v < height; ++v) {
      for (int u = 0; u < width; ++u) {
        const double x = stride * u + 0.5 * (stride - 1) + tx, y = stride * v + 0.5 * (stride - 1) + ty;
        double norm = 0;
        std::vector<double> f;
        for (const Wave& w : waves_) {
          f.push_back(std::sin(w.a * x + w.b * y + w.phase));
          norm += f.back() * f.back();
        }
        for (double value : f) map.data.push_back(static_cast<float>(value / std::sqrt(norm)));
      }
    }
    return map;
  }

 private:
  struct Wave {
    double a, b, phase;
  };
  std::vector<Wave> waves_;
};

}  // namespace testing
}  // namespace superncn
