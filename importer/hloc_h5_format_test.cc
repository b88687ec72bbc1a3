#include "importer/hloc_h5_format.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>

#include "tests/test_support.h"

namespace superncn {
namespace {

ImageFeatures Features(int n, float offset) {
  ImageFeatures f;
  f.keypoints.cols = 2;
  for (int i = 0; i < n; ++i) f.keypoints.data.insert(f.keypoints.data.end(), {offset + 2.0f * i + 0.5f, 3.5f});
  f.descriptors.rows = n;
  f.descriptors.cols = 2;
  f.descriptors.is_float = true;
  for (int i = 0; i < n; ++i) f.descriptors.data_f32.insert(f.descriptors.data_f32.end(), {1.0f * i, -1.0f * i});
  return f;
}

TEST(HlocH5Format, RoundTripsWithNestedNamesFloat16AndTheHalfPixelShift) {
  testing::TempDir dir;
  const std::vector<std::string> names = {"sub/a.jpg", "b.jpg"};
  WriteHlocFeatures(dir.File("f.h5"), names, {Features(4, 10), Features(3, 20)}, {{64, 48}, {64, 48}}, true);
  // Stored in either order: (b, sub/a) swaps the roles.
  WriteHlocMatches(dir.File("m.h5"), {{"b.jpg", "sub/a.jpg", {{0, 3}, {2, 1}}, "", 0, ""}}, {3});
  const ImportData data = ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
  ASSERT_EQ(data.features.size(), 2u);
  const auto& a = data.features.at("sub/a.jpg");
  EXPECT_EQ(a.keypoints.rows(), 4);
  EXPECT_FLOAT_EQ(a.keypoints.data[0], 10.5f);  // float16 is exact for these values
  EXPECT_FLOAT_EQ(a.keypoints.data[1], 3.5f);
  EXPECT_TRUE(a.descriptors.is_float);
  EXPECT_FLOAT_EQ(a.descriptors.data_f32[2 * 3 + 1], -3.0f);  // [N, D] after transposition
  ASSERT_EQ(data.pairs.size(), 1u);
  EXPECT_EQ(data.pairs[0].name1, "b.jpg");
  EXPECT_EQ(data.pairs[0].name2, "sub/a.jpg");
  EXPECT_EQ(data.pairs[0].matches, (FeatureMatches{{0, 3}, {2, 1}}));
  EXPECT_NO_THROW(ValidateImportData(data));
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ImportError& e) {
    return e.what();
  }
  return "";
}

TEST(HlocH5Format, NamesFileAndKeyOfEveryMalformedInput) {
  testing::TempDir dir;
  WriteHlocFeatures(dir.File("f.h5"), {"a.jpg", "b.jpg"}, {Features(4, 10), Features(3, 20)}, {{64, 48}, {64, 48}}, false);
  // Unknown image in a pair key.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "zz.jpg", {{0, 1}}, "", 0, ""}}, {4});
  EXPECT_NE(ErrorOf([&] { ReadHlocH5(dir.File("f.h5"), dir.File("m.h5")); }).find("a.jpg/zz.jpg: unknown image 'zz.jpg'"),
            std::string::npos);
  // matches0 of the wrong length.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "b.jpg", {{0, 1}}, "", 0, ""}}, {2});
  EXPECT_NE(ErrorOf([&] { ReadHlocH5(dir.File("f.h5"), dir.File("m.h5")); }).find("matches0: has 2 entries"),
            std::string::npos);
  // Index out of range: found by validation, naming the key.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "b.jpg", {{0, 7}}, "", 0, ""}}, {4});
  const ImportData data = ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
  EXPECT_NE(ErrorOf([&] { ValidateImportData(data); }).find("m.h5:/a.jpg/b.jpg: match 0 (0, 7) is out of range"),
            std::string::npos);
  // Truncated / not HDF5.
  const std::string bytes = testing::ReadFileBytes(dir.File("f.h5"));
  std::ofstream(dir.File("t.h5"), std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  EXPECT_NE(ErrorOf([&] { ReadHlocH5(dir.File("t.h5"), dir.File("m.h5")); }).find("t.h5"), std::string::npos);
  std::ofstream(dir.File("x.h5")) << "not hdf5";
  EXPECT_NE(ErrorOf([&] { ReadHlocH5(dir.File("x.h5"), dir.File("m.h5")); }).find("x.h5: not an HDF5 file"),
            std::string::npos);
}

}  // namespace
}  // namespace superncn
