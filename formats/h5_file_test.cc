#include "formats/h5_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "tests/test_support.h"

namespace superncn::h5 {
namespace {

float Bits(uint32_t bits) {
  float v;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

TEST(HalfPrecision, ExactlyTheHalfNumbersAreExact) {
  const float two_24 = std::ldexp(1.0f, -24);
  for (const float v : {0.0f, -0.0f, 1.0f, -1.0f, 0.5f + std::ldexp(1.0f, -11), 65504.0f, -65504.0f,
                        std::ldexp(1.0f, -14), two_24, 3 * two_24, 1023 * two_24}) {
    EXPECT_TRUE(ExactInHalfPrecision({v})) << v;
  }
  for (const float v : {1.0f + std::ldexp(1.0f, -11), 65520.0f, 65536.0f, 0.1f, 1.5f * two_24, 0.5f * two_24,
                        std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN(),
                        std::numeric_limits<float>::denorm_min(), Bits(0x3F800001u)}) {
    EXPECT_FALSE(ExactInHalfPrecision({v})) << v;
  }
  EXPECT_TRUE(ExactInHalfPrecision({}));
  EXPECT_FALSE(ExactInHalfPrecision({1.0f, 0.1f}));
}

TEST(HalfPrecision, ExactValuesAreWrittenInTwoBytesAndReadBackBitForBit) {
  testing::TempDir dir;
  const std::string path = dir.File("half.h5");
  // Every finite half number (normal, subnormal, zero) as a float, and random floats that are not halves.
  std::vector<float> halves;
  for (int exponent = -14; exponent <= 15; ++exponent) {  // normals
    for (int k = 1; k < 1024; k += 7)
      halves.push_back((exponent % 2 ? -1.0f : 1.0f) * std::ldexp(1.0f + k / 1024.0f, exponent));
  }
  for (int k = 0; k < 1024; ++k) halves.push_back(std::ldexp(static_cast<float>(k), -24));  // subnormals and 0
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(-1, 1);
  std::vector<float> floats(1000);
  for (float& v : floats) v = unit(rng);
  ASSERT_TRUE(ExactInHalfPrecision(halves));
  ASSERT_FALSE(ExactInHalfPrecision(floats));
  {
    const Handle file = CreateFile(path);
    WriteFloatDataset(file.get(), "halves", {halves.size()}, halves);
    WriteFloatDataset(file.get(), "floats", {floats.size() / 2, 2}, floats);
  }
  const Handle file = OpenFile(path, false);
  for (const auto& [name, values, bytes] :
       {std::make_tuple("halves", &halves, size_t{2}), std::make_tuple("floats", &floats, size_t{4})}) {
    const Handle ds(H5Dopen2(file.get(), name, H5P_DEFAULT), H5Dclose);
    const Handle type(H5Dget_type(ds.get()), H5Tclose);
    EXPECT_EQ(H5Tget_size(type.get()), bytes) << name;
    std::vector<hsize_t> dims;
    const std::vector<float> read = ReadDataset<float>(file.get(), name, H5T_NATIVE_FLOAT, path, &dims);
    ASSERT_EQ(read.size(), values->size());
    for (size_t i = 0; i < read.size(); ++i) {
      ASSERT_EQ(std::memcmp(&read[i], &(*values)[i], sizeof(float)), 0) << name << " " << i << ": " << (*values)[i];
    }
  }
}

}  // namespace
}  // namespace superncn::h5
