#include "refinement/half_precision.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

namespace superncn {
namespace {

float FloatOfBits(uint32_t bits) {
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

uint32_t BitsOfFloat(float f) {
  uint32_t bits;
  std::memcpy(&bits, &f, sizeof bits);
  return bits;
}

TEST(HalfPrecision, EveryHalfConvertsToItsExactFloat) {
  std::vector<uint16_t> halves(65536);
  for (size_t i = 0; i < halves.size(); ++i) halves[i] = static_cast<uint16_t>(i);
  std::vector<float> fast(halves.size()), portable(halves.size());
  HalvesToFloats(halves.data(), halves.size(), fast.data());
  HalvesToFloatsPortable(halves.data(), halves.size(), portable.data());
  EXPECT_EQ(fast[0x3c00], 1.0f);
  EXPECT_EQ(fast[0xc000], -2.0f);
  EXPECT_EQ(fast[0x7bff], 65504.0f);               // the largest half
  EXPECT_EQ(fast[0x0001], std::ldexp(1.0f, -24));  // the smallest subnormal
  EXPECT_EQ(fast[0x7c00], std::numeric_limits<float>::infinity());
  for (size_t i = 0; i < halves.size(); ++i) {
    if (std::isnan(portable[i])) {
      EXPECT_TRUE(std::isnan(fast[i])) << std::hex << i;
    } else {
      EXPECT_EQ(BitsOfFloat(fast[i]), BitsOfFloat(portable[i])) << std::hex << i;
    }
  }
}

TEST(HalfPrecision, FloatsRoundToNearestEvenTheSameOnBothPaths) {
  // Each finite half, the ties halfway to its neighbour and a float either side of them, random values of the
  // features' range, subnormals, overflow and infinities: the fast path and the portable one must agree bit for bit.
  std::vector<float> values;
  for (uint32_t h = 0; h < 0x7c00; ++h) {
    float lo, hi;
    const uint16_t a = static_cast<uint16_t>(h), b = static_cast<uint16_t>(h + 1);
    HalvesToFloatsPortable(&a, 1, &lo);
    HalvesToFloatsPortable(&b, 1, &hi);
    const float tie = lo + (hi - lo) / 2;
    for (const float v : {lo, tie, std::nextafter(tie, 0.0f), std::nextafter(tie, 1e9f)}) {
      values.push_back(v);
      values.push_back(-v);
    }
  }
  std::mt19937 random(7);
  std::uniform_real_distribution<float> uniform(-1.5f, 1.5f);
  for (int i = 0; i < 100000; ++i) values.push_back(uniform(random));
  for (const float v :
       {1e-30f, -1e-30f, std::ldexp(1.0f, -25), 65519.0f, 65520.0f, 1e6f, -1e6f, std::numeric_limits<float>::infinity(),
        -std::numeric_limits<float>::infinity(), FloatOfBits(0x00000001)}) {
    values.push_back(v);
  }
  std::vector<uint16_t> fast(values.size()), portable(values.size());
  FloatsToHalves(values.data(), values.size(), fast.data());
  FloatsToHalvesPortable(values.data(), values.size(), portable.data());
  size_t differ = 0;
  for (size_t i = 0; i < values.size(); ++i) {
    if (fast[i] != portable[i] && ++differ <= 5)
      ADD_FAILURE() << "value " << values[i] << " (bits " << std::hex << BitsOfFloat(values[i]) << ")";
  }
  EXPECT_EQ(differ, 0u);
  // Ties to even: 1 + 2^-11 lies halfway between 1 (even) and 1 + 2^-10; 1 + 3 * 2^-11 between two halves, the
  // upper of which is even.
  const float ties[2] = {1.0f + std::ldexp(1.0f, -11), 1.0f + 3 * std::ldexp(1.0f, -11)};
  uint16_t rounded[2];
  FloatsToHalves(ties, 2, rounded);
  EXPECT_EQ(rounded[0], 0x3c00);
  EXPECT_EQ(rounded[1], 0x3c02);
  const float big = 65520.0f;  // halfway to the next power of two: rounds to infinity
  FloatsToHalves(&big, 1, rounded);
  EXPECT_EQ(rounded[0], 0x7c00);
}

TEST(HalfPrecision, RoundTripsOddLengths) {
  // The vector loops work 8 at a time: every length up to two blocks and a tail.
  for (size_t n = 0; n <= 19; ++n) {
    std::vector<float> in(n), back(n);
    for (size_t i = 0; i < n; ++i) in[i] = 0.25f * static_cast<float>(i) - 1.0f;  // exact in half precision
    std::vector<uint16_t> halves(n);
    FloatsToHalves(in.data(), n, halves.data());
    HalvesToFloats(halves.data(), n, back.data());
    EXPECT_EQ(back, in) << n;
  }
}

}  // namespace
}  // namespace superncn
