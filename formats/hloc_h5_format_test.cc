#include "formats/hloc_h5_format.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <cstdint>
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

// Adds a link to a features file: `make` gets the file and its group "sub".
void AddLink(const std::string& path, const std::function<void(hid_t file, hid_t sub)>& make) {
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  const hid_t sub = H5Gopen2(file, "sub", H5P_DEFAULT);
  make(file, sub);
  H5Gclose(sub);
  H5Fclose(file);
}

TEST(HlocH5Format, RefusesLinkCyclesAndSoftOrExternalLinksNamingThem) {
  testing::TempDir dir;
  const auto fresh = [&] {
    WriteHlocFeatures(dir.File("f.h5"), {"sub/a.jpg", "b.jpg"}, {Features(4, 10), Features(3, 20)},
                      {{64, 48}, {64, 48}}, true);
    WriteHlocMatches(dir.File("m.h5"), {{"b.jpg", "sub/a.jpg", {{0, 3}}, "", 0, ""}}, {3});
  };
  const auto error = [&] {
    return testing::ErrorOf<InputFileError>([&] { ReadHlocH5(dir.File("f.h5"), dir.File("m.h5")); });
  };
  fresh();  // a hard link back to the group itself: the walk once recursed until the stack overflowed
  AddLink(dir.File("f.h5"), [](hid_t, hid_t sub) { H5Lcreate_hard(sub, ".", sub, "again", H5P_DEFAULT, H5P_DEFAULT); });
  EXPECT_NE(error().find("f.h5:/sub/again: a group reached a second time"), std::string::npos) << error();
  fresh();
  AddLink(dir.File("f.h5"), [](hid_t, hid_t sub) { H5Lcreate_soft("/sub", sub, "loop", H5P_DEFAULT, H5P_DEFAULT); });
  EXPECT_NE(error().find("f.h5:/sub/loop: a soft or external link"), std::string::npos) << error();
  fresh();
  AddLink(dir.File("f.h5"), [](hid_t file, hid_t) {
    H5Lcreate_external("/etc/passwd", "/", file, "elsewhere", H5P_DEFAULT, H5P_DEFAULT);
  });
  EXPECT_NE(error().find("f.h5:/elsewhere: a soft or external link"), std::string::npos) << error();
}

TEST(HlocH5Format, NamesFileAndKeyOfEveryMalformedInput) {
  testing::TempDir dir;
  WriteHlocFeatures(dir.File("f.h5"), {"a.jpg", "b.jpg"}, {Features(4, 10), Features(3, 20)}, {{64, 48}, {64, 48}},
                    false);
  // Unknown image in a pair key.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "zz.jpg", {{0, 1}}, "", 0, ""}}, {4});
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
            }).find("a.jpg/zz.jpg: unknown image 'zz.jpg'"),
            std::string::npos);
  // matches0 of the wrong length.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "b.jpg", {{0, 1}}, "", 0, ""}}, {2});
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
            }).find("matches0: has 2 entries"),
            std::string::npos);
  // Index out of range: refused while reading, naming the key and the image.
  WriteHlocMatches(dir.File("m.h5"), {{"a.jpg", "b.jpg", {{0, 7}}, "", 0, ""}}, {4});
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
            }).find("m.h5:/a.jpg/b.jpg/matches0[0]: index 7 is out of range: image 'b.jpg' has 3 keypoints"),
            std::string::npos);
  // Truncated / not HDF5.
  const std::string bytes = testing::ReadFileBytes(dir.File("f.h5"));
  std::ofstream(dir.File("t.h5"), std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] { ReadHlocH5(dir.File("t.h5"), dir.File("m.h5")); }).find("t.h5"),
            std::string::npos);
  std::ofstream(dir.File("x.h5")) << "not hdf5";
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("x.h5"), dir.File("m.h5"));
            }).find("x.h5: not an HDF5 file"),
            std::string::npos);
}

// Writes one dataset `path` (groups created) of `type` with `values` (memory type `mem_type`) into a new file.
void WriteRawDataset(const std::string& file_path, const std::string& group_path, const std::string& name, hid_t type,
                     hid_t mem_type, const std::vector<hsize_t>& dims, const void* values) {
  const hid_t file = H5Fcreate(file_path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t group = H5Gcreate2(file, group_path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t ds = H5Dcreate2(group, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values), 0);
  H5Dclose(ds);
  H5Sclose(space);
  H5Gclose(group);
  H5Pclose(lcpl);
  H5Fclose(file);
}

// Issue 21, case 1 and 8: indices are never narrowed silently, odd layouts and shapes are named.
TEST(HlocH5Format, RefusesIndicesThatWouldBeNarrowedAndOldLayouts) {
  testing::TempDir dir;
  WriteHlocFeatures(dir.File("f.h5"), {"a.jpg", "b.jpg"}, {Features(4, 10), Features(3, 20)}, {{64, 48}, {64, 48}},
                    false);
  // int64 2^32 + 1 once wrapped to keypoint 1.
  const std::vector<int64_t> wide = {(int64_t{1} << 32) + 1, -1, -1, -1};
  WriteRawDataset(dir.File("m.h5"), "a.jpg/b.jpg", "matches0", H5T_STD_I64LE, H5T_NATIVE_INT64, {4}, wide.data());
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
            }).find("index 4294967297 is out of range"),
            std::string::npos);
  // A float index 3.9 was stored as 3.
  const std::vector<double> fractional = {3.9, -1, -1, -1};
  WriteRawDataset(dir.File("m.h5"), "a.jpg/b.jpg", "matches0", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {4},
                  fractional.data());
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f.h5"), dir.File("m.h5"));
            }).find("matches0: keypoint indices must be integers"),
            std::string::npos);
  // hloc's old flat layout ("a.jpg-b.jpg" at the top level) imported 0 pairs without a word.
  const std::vector<int32_t> flat = {1, -1, -1, -1};
  WriteRawDataset(dir.File("m.h5"), "a.jpg-b.jpg", "matches0", H5T_STD_I32LE, H5T_NATIVE_INT32, {4}, flat.data());
  EXPECT_NE(
      testing::ErrorOf<InputFileError>([&] { ReadHlocH5(dir.File("f.h5"), dir.File("m.h5")); }).find("old flat layout"),
      std::string::npos);
  // A matches file without any pair.
  WriteRawDataset(dir.File("m.h5"), "meta", "version", H5T_STD_I32LE, H5T_NATIVE_INT32, {1}, flat.data());
  EXPECT_NE(
      testing::ErrorOf<InputFileError>([&] { ReadHlocH5(dir.File("f.h5"), dir.File("m.h5")); }).find("no pair groups"),
      std::string::npos);
  // Keypoints [N, 3] are named by their shape, not "rank 2".
  const std::vector<float> xyz(12, 1.0f);
  WriteRawDataset(dir.File("f3.h5"), "a.jpg", "keypoints", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {4, 3}, xyz.data());
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ReadHlocH5(dir.File("f3.h5"), dir.File("m.h5"));
            }).find("expected shape [N, 2], got [4, 3]"),
            std::string::npos);
}

}  // namespace
}  // namespace superncn
