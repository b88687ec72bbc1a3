#include "matcher/conv4d.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "matcher/feature_network.h"

namespace superncn {

Conv4dImpl::Conv4dImpl(int in_channels, int out_channels, int kernel_size, int64_t max_chunk_elements)
    : in_channels_(in_channels),
      out_channels_(out_channels),
      kernel_size_(kernel_size),
      max_chunk_elements_(max_chunk_elements) {
  if (kernel_size % 2 != 1) throw std::invalid_argument("Conv4d: kernel_size must be odd");
  if (in_channels < 1 || out_channels < 1) throw std::invalid_argument("Conv4d: channels must be >= 1");
  const int k = kernel_size;
  // PyTorch's default initialisation (kaiming uniform with a = sqrt(5)) for fan_in = Cin * k^4.
  const double bound = 1.0 / std::sqrt(static_cast<double>(in_channels) * k * k * k * k);
  weight = register_parameter("weight", torch::empty({out_channels, in_channels, k, k, k, k}).uniform_(-bound, bound));
  bias = register_parameter("bias", torch::empty({out_channels}).uniform_(-bound, bound));
}

torch::Tensor Conv4dImpl::forward(const torch::Tensor& x) {
  CheckShape(x, {-1, in_channels_, -1, -1, -1, -1}, "Conv4d input");
  // Inference takes the conv2d path (about 2x faster on CPU); training keeps the conv3d path, whose backward has
  // been trained with.
  const bool needs_grad = torch::GradMode::is_enabled() && (x.requires_grad() || weight.requires_grad());
  return needs_grad ? ForwardConv3d(x) : ForwardConv2d(x);
}

torch::Tensor Conv4dImpl::ForwardConv3d(const torch::Tensor& x) const {
  const int64_t B = x.size(0), hA = x.size(2), wA = x.size(3), hB = x.size(4), wB = x.size(5);
  const int k = kernel_size_, p = k / 2;
  // [B, hA, Cin, wA, hB, wB]: hA becomes part of the conv3d batch.
  const torch::Tensor rows = x.permute({0, 2, 1, 3, 4, 5});
  torch::Tensor out = torch::empty({B, hA, out_channels_, wA, hB, wB}, x.options());
  const int64_t per_row = B * out_channels_ * wA * hB * wB;
  const int64_t chunk =
      std::max<int64_t>(1, std::min<int64_t>(hA, max_chunk_elements_ / std::max<int64_t>(1, per_row)));
  for (int64_t i0 = 0; i0 < hA; i0 += chunk) {
    const int64_t i1 = std::min(hA, i0 + chunk);
    // Input rows this chunk's outputs read: [i0 - p, i1 + p) clipped to the volume (zero padding elsewhere).
    const int64_t r0 = std::max<int64_t>(0, i0 - p), r1 = std::min(hA, i1 + p);
    const torch::Tensor in = rows.slice(1, r0, r1).contiguous();  // [B, r1 - r0, Cin, wA, hB, wB]
    torch::Tensor acc = out.slice(1, i0, i1);
    acc.zero_();
    for (int di = 0; di < k; ++di) {
      // Output row i reads input row i + di - p. Rows of the chunk whose input row exists:
      const int64_t o0 = std::max(i0, r0 - (di - p)), o1 = std::min(i1, r1 - (di - p));
      if (o0 >= o1) continue;
      const int64_t in0 = o0 + di - p - r0, n = o1 - o0;
      const torch::Tensor src = in.slice(1, in0, in0 + n).reshape({B * n, in_channels_, wA, hB, wB});
      const torch::Tensor y = torch::conv3d(src, weight.select(2, di), {}, 1, p);  // [B*n, Cout, wA, hB, wB]
      acc.slice(1, o0 - i0, o1 - i0).add_(y.view({B, n, out_channels_, wA, hB, wB}));
    }
  }
  out.add_(bias.view({1, 1, out_channels_, 1, 1, 1}));
  return out.permute({0, 2, 1, 3, 4, 5}).contiguous();
}

torch::Tensor Conv4dImpl::ForwardConv2d(const torch::Tensor& x) const {
  torch::NoGradGuard no_grad;
  const int64_t B = x.size(0), hA = x.size(2), wA = x.size(3), hB = x.size(4), wB = x.size(5);
  const int64_t k = kernel_size_, p = k / 2, cin = in_channels_, cout = out_channels_;
  const int64_t plane = hB * wB;
  torch::Tensor out = torch::empty({B, cout, hA, wA, hB, wB}, x.options());
  if (cin <= cout) {
    // The k^2 shifts over (hA, wA) become input channels, so one conv2d over (hB, wB) applies the whole kernel:
    // weight [Cout, (a, c, Cin), e, g].
    const torch::Tensor w = weight.permute({0, 2, 3, 1, 4, 5}).reshape({cout, k * k * cin, k, k}).contiguous();
    const int64_t chunk =
        std::clamp<int64_t>(max_chunk_elements_ / std::max<int64_t>(1, wA * k * k * cin * plane), 1, hA);
    for (int64_t b = 0; b < B; ++b) {
      const torch::Tensor padded =
          torch::constant_pad_nd(x[b], {0, 0, 0, 0, p, p, p, p});  // [Cin, hA+2p, wA+2p, hB, wB]
      for (int64_t i0 = 0; i0 < hA; i0 += chunk) {
        const int64_t n = std::min(hA, i0 + chunk) - i0;
        torch::Tensor cols = torch::empty({n, wA, k * k, cin, hB, wB}, x.options());
        for (int64_t a = 0; a < k; ++a) {
          for (int64_t c = 0; c < k; ++c) {
            cols.select(2, a * k + c)
                .copy_(padded.slice(1, i0 + a, i0 + a + n).slice(2, c, c + wA).permute({1, 2, 0, 3, 4}));
          }
        }
        const torch::Tensor y = torch::conv2d(cols.view({n * wA, k * k * cin, hB, wB}), w, {}, 1, p);
        out[b].slice(1, i0, i0 + n).copy_(y.view({n, wA, cout, hB, wB}).permute({2, 0, 1, 3, 4}));
      }
    }
  } else {
    // One conv2d over (hB, wB) whose output channels are the k^2 (a, c) taps of every output channel, then k^2
    // shifted sums over (hA, wA): weight [(a, c, Cout), Cin, e, g].
    const torch::Tensor w = weight.permute({2, 3, 0, 1, 4, 5}).reshape({k * k * cout, cin, k, k}).contiguous();
    const int64_t chunk =
        std::clamp<int64_t>(max_chunk_elements_ / std::max<int64_t>(1, wA * k * k * cout * plane) - 2 * p, 1, hA);
    for (int64_t b = 0; b < B; ++b) {
      const torch::Tensor rows = x[b].permute({1, 2, 0, 3, 4});  // [hA, wA, Cin, hB, wB]
      for (int64_t i0 = 0; i0 < hA; i0 += chunk) {
        const int64_t i1 = std::min(hA, i0 + chunk);
        const int64_t r0 = std::max<int64_t>(0, i0 - p), r1 = std::min(hA, i1 + p), m = r1 - r0;
        const torch::Tensor z = torch::conv2d(rows.slice(0, r0, r1).reshape({m * wA, cin, hB, wB}), w, {}, 1, p)
                                    .view({m, wA, k, k, cout, hB, wB});
        const torch::Tensor zp = torch::constant_pad_nd(z, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, p, p});  // zero wA borders
        torch::Tensor acc = torch::zeros({i1 - i0, wA, cout, hB, wB}, x.options());
        for (int64_t a = 0; a < k; ++a) {
          // Output row o reads input row o + a - p; keep the rows where that row lies in [r0, r1).
          const int64_t o0 = std::max(i0, r0 - (a - p)), o1 = std::min(i1, r1 - (a - p));
          if (o0 >= o1) continue;
          const int64_t z0 = o0 + a - p - r0;
          for (int64_t c = 0; c < k; ++c) {
            acc.slice(0, o0 - i0, o1 - i0)
                .add_(zp.slice(0, z0, z0 + (o1 - o0)).slice(1, c, c + wA).select(2, a).select(2, c));
          }
        }
        out[b].slice(1, i0, i1).copy_(acc.permute({2, 0, 1, 3, 4}));
      }
    }
  }
  out.add_(bias.view({1, cout, 1, 1, 1, 1}));
  return out;
}

torch::Tensor Conv4dReference(const torch::Tensor& x, const torch::Tensor& weight, const torch::Tensor& bias) {
  const int64_t B = x.size(0), Cin = x.size(1), hA = x.size(2), wA = x.size(3), hB = x.size(4), wB = x.size(5);
  const int64_t Cout = weight.size(0), k = weight.size(2), p = k / 2;
  auto xa = x.accessor<float, 6>();
  auto wa = weight.accessor<float, 6>();
  torch::Tensor out = torch::zeros({B, Cout, hA, wA, hB, wB});
  auto oa = out.accessor<float, 6>();
  for (int64_t b = 0; b < B; ++b)
    for (int64_t co = 0; co < Cout; ++co)
      for (int64_t i = 0; i < hA; ++i)
        for (int64_t j = 0; j < wA; ++j)
          for (int64_t u = 0; u < hB; ++u)
            for (int64_t v = 0; v < wB; ++v) {
              double s = bias[co].item<float>();
              for (int64_t ci = 0; ci < Cin; ++ci)
                for (int64_t a = 0; a < k; ++a)
                  for (int64_t c = 0; c < k; ++c)
                    for (int64_t e = 0; e < k; ++e)
                      for (int64_t g = 0; g < k; ++g) {
                        const int64_t ii = i + a - p, jj = j + c - p, uu = u + e - p, vv = v + g - p;
                        if (ii < 0 || jj < 0 || uu < 0 || vv < 0 || ii >= hA || jj >= wA || uu >= hB || vv >= wB)
                          continue;
                        s += xa[b][ci][ii][jj][uu][vv] * wa[co][ci][a][c][e][g];
                      }
              oa[b][co][i][j][u][v] = static_cast<float>(s);
            }
  return out;
}

}  // namespace superncn
