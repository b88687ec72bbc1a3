// IEEE half precision (binary16) for the refinement's stored windows: float -> half rounds to nearest, ties to even;
// half -> float is exact. The x86 F16C instructions when the CPU has them (chosen at run time), a portable loop
// otherwise: both give the same bits for every finite value, so windows cut on one machine refine the same on another.
#pragma once

#include <cstddef>
#include <cstdint>

namespace superncn {

// out[i] = the half-precision bits of in[i], for i < n.
void FloatsToHalves(const float* in, size_t n, uint16_t* out);
// out[i] = the float value of half-precision bits in[i], for i < n.
void HalvesToFloats(const uint16_t* in, size_t n, float* out);

// The portable loops alone (what FloatsToHalves / HalvesToFloats do without F16C), for tests.
void FloatsToHalvesPortable(const float* in, size_t n, uint16_t* out);
void HalvesToFloatsPortable(const uint16_t* in, size_t n, float* out);

}  // namespace superncn
