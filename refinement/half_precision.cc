#include "refinement/half_precision.h"

#include <Eigen/Core>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SUPERNCN_HAS_F16C_PATH 1
#endif

namespace superncn {
namespace {

#ifdef SUPERNCN_HAS_F16C_PATH
__attribute__((target("avx,f16c"))) void FloatsToHalvesF16c(const float* in, size_t n, uint16_t* out) {
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m128i h = _mm256_cvtps_ph(_mm256_loadu_ps(in + i), _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + i), h);
  }
  for (; i < n; ++i) out[i] = _cvtss_sh(in[i], _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
}

__attribute__((target("avx,f16c"))) void HalvesToFloatsF16c(const uint16_t* in, size_t n, float* out) {
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    _mm256_storeu_ps(out + i, _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(in + i))));
  }
  for (; i < n; ++i) out[i] = _cvtsh_ss(in[i]);
}

bool HasF16c() { return __builtin_cpu_supports("avx") && __builtin_cpu_supports("f16c"); }
#endif

}  // namespace

void FloatsToHalvesPortable(const float* in, size_t n, uint16_t* out) {
  for (size_t i = 0; i < n; ++i) out[i] = Eigen::numext::bit_cast<uint16_t>(Eigen::half(in[i]));
}

void HalvesToFloatsPortable(const uint16_t* in, size_t n, float* out) {
  for (size_t i = 0; i < n; ++i) out[i] = static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(in[i]));
}

void FloatsToHalves(const float* in, size_t n, uint16_t* out) {
#ifdef SUPERNCN_HAS_F16C_PATH
  if (HasF16c()) return FloatsToHalvesF16c(in, n, out);
#endif
  FloatsToHalvesPortable(in, n, out);
}

void HalvesToFloats(const uint16_t* in, size_t n, float* out) {
#ifdef SUPERNCN_HAS_F16C_PATH
  if (HasF16c()) return HalvesToFloatsF16c(in, n, out);
#endif
  HalvesToFloatsPortable(in, n, out);
}

}  // namespace superncn
