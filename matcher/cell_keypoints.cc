#include "matcher/cell_keypoints.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace superncn {

const ChoiceTable<SubpixelMethod>& SubpixelMethodChoices() {
  static const ChoiceTable<SubpixelMethod> kChoices = {{"none", SubpixelMethod::kNone},
                                                       {"parabola", SubpixelMethod::kParabola},
                                                       {"centroid", SubpixelMethod::kCentroid}};
  return kChoices;
}

SubpixelMethod ParseSubpixelMethod(const std::string& name) {
  return ParseChoice(SubpixelMethodChoices(), "keypoint sub-pixel method", name);
}

std::string SubpixelMethodName(SubpixelMethod subpixel) {
  return ChoiceName(SubpixelMethodChoices(), "keypoint sub-pixel method", subpixel);
}

namespace {

// The sub-pixel offset (dx, dy) of the argmax pixel (x, y) of prob [H, W].
void SubpixelOffset(const std::vector<float>& prob, int H, int W, int x, int y, SubpixelMethod subpixel, float* dx,
                    float* dy) {
  *dx = *dy = 0;
  auto p = [&](int xx, int yy) {
    return prob[static_cast<size_t>(std::clamp(yy, 0, H - 1)) * W + std::clamp(xx, 0, W - 1)];
  };
  if (subpixel == SubpixelMethod::kParabola) {
    auto peak = [](float before, float at, float after) {
      const double l0 = std::log(std::max(before, 1e-12f)), l1 = std::log(std::max(at, 1e-12f)),
                   l2 = std::log(std::max(after, 1e-12f));
      const double curvature = l0 - 2 * l1 + l2;
      if (!(curvature < 0)) return 0.0f;  // not a peak along this axis
      return static_cast<float>(std::clamp(0.5 * (l0 - l2) / curvature, -0.5, 0.5));
    };
    *dx = peak(p(x - 1, y), p(x, y), p(x + 1, y));
    *dy = peak(p(x, y - 1), p(x, y), p(x, y + 1));
  } else if (subpixel == SubpixelMethod::kCentroid) {
    double sum = 0, sx = 0, sy = 0;
    for (int oy = -1; oy <= 1; ++oy) {
      for (int ox = -1; ox <= 1; ++ox) {
        if (x + ox < 0 || x + ox >= W || y + oy < 0 || y + oy >= H) continue;
        const double v = p(x + ox, y + oy);
        sum += v;
        sx += v * ox;
        sy += v * oy;
      }
    }
    if (sum > 0) {
      *dx = static_cast<float>(sx / sum);
      *dy = static_cast<float>(sy / sum);
    }
  }
}

// The maximum of prob [H, W] over the (2r+1) x (2r+1) window around each pixel (clipped at the border); separable.
std::vector<float> WindowMaximum(const std::vector<float>& prob, int H, int W, int r) {
  std::vector<float> rows(prob.size()), out(prob.size());
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      float m = prob[static_cast<size_t>(y) * W + x];
      for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx)
        m = std::max(m, prob[static_cast<size_t>(y) * W + xx]);
      rows[static_cast<size_t>(y) * W + x] = m;
    }
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      float m = rows[static_cast<size_t>(y) * W + x];
      for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy)
        m = std::max(m, rows[static_cast<size_t>(yy) * W + x]);
      out[static_cast<size_t>(y) * W + x] = m;
    }
  }
  return out;
}

}  // namespace

CellKeypoints SelectCellKeypoints(const std::vector<float>& prob, int H, int W, float threshold,
                                  SubpixelMethod subpixel, int nms_radius) {
  if (H % 16 != 0 || W % 16 != 0 || prob.size() != static_cast<size_t>(H) * W) {
    throw std::invalid_argument("SelectCellKeypoints: prob must be H x W with H, W multiples of 16");
  }
  if (nms_radius < 0 || nms_radius > kMaxKeypointNmsRadius) {
    throw std::invalid_argument("SelectCellKeypoints: nms_radius must be in [0, " +
                                std::to_string(kMaxKeypointNmsRadius) + "]");
  }
  const std::vector<float> window_max = nms_radius > 0 ? WindowMaximum(prob, H, W, nms_radius) : std::vector<float>();
  CellKeypoints k;
  k.cells_h = H / 16;
  k.cells_w = W / 16;
  k.by_cell.resize(static_cast<size_t>(k.cells_h) * k.cells_w);
  for (int cr = 0; cr < k.cells_h; ++cr) {
    for (int cc = 0; cc < k.cells_w; ++cc) {
      const int cell = cr * k.cells_w + cc;
      for (int q = 0; q < 4; ++q) {
        const int y0 = cr * 16 + (q / 2) * 8, x0 = cc * 16 + (q % 2) * 8;
        int best_y = y0, best_x = x0;
        float best = -1;
        for (int y = y0; y < y0 + 8; ++y) {
          for (int x = x0; x < x0 + 8; ++x) {
            const float p = prob[static_cast<size_t>(y) * W + x];
            if (nms_radius > 0 && p < window_max[static_cast<size_t>(y) * W + x]) continue;  // not a local maximum
            if (p > best) {  // strict: the first maximum in raster order wins, deterministically
              best = p;
              best_y = y;
              best_x = x;
            }
          }
        }
        if (best < 0 || best < threshold) continue;  // best < 0: no local maximum in the quadrant
        float dx = 0, dy = 0;
        SubpixelOffset(prob, H, W, best_x, best_y, subpixel, &dx, &dy);
        k.by_cell[cell].push_back(k.size());
        k.xy.insert(k.xy.end(), {best_x + dx, best_y + dy});
        k.score.push_back(best);
        k.cell.push_back(cell);
      }
    }
  }
  return k;
}

CellKeypoints CellCentreKeypoints(int cells_h, int cells_w) {
  CellKeypoints k;
  k.cells_h = cells_h;
  k.cells_w = cells_w;
  k.by_cell.resize(static_cast<size_t>(cells_h) * cells_w);
  for (int cr = 0; cr < cells_h; ++cr) {
    for (int cc = 0; cc < cells_w; ++cc) {
      const int cell = cr * cells_w + cc;
      k.by_cell[cell].push_back(k.size());
      k.xy.insert(k.xy.end(), {cc * 16 + 7.5f, cr * 16 + 7.5f});  // centre of pixels 0..15
      k.score.push_back(1.0f);
      k.cell.push_back(cell);
    }
  }
  return k;
}

}  // namespace superncn
