#include "formats/colmap_text_format.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>

#include "tests/test_support.h"

namespace superncn {
namespace {

TEST(ColmapTextFormat, RoundTripsFeaturesAndMatches) {
  testing::TempDir dir;
  ImageFeatures f;
  f.keypoints = Keypoints{4, {1.5f, 2.5f, 3.0f, 0.1f, 10.25f, 20.75f, 1.0f, -0.5f}};
  f.descriptors.rows = 2;
  f.descriptors.cols = 3;
  f.descriptors.data_u8 = {0, 128, 255, 1, 2, 3};
  WriteColmapTextFeatures(dir.File("kp/a.jpg.txt"), f);
  const ImageFeatures back = ReadColmapTextFeatures(dir.File("kp/a.jpg.txt"));
  EXPECT_EQ(back.keypoints.data, f.keypoints.data);
  EXPECT_EQ(back.descriptors.data_u8, f.descriptors.data_u8);

  const std::vector<PairMatches> pairs = {{"a.jpg", "b.jpg", {{0, 1}, {1, 0}}, "", 0, ""},
                                          {"a.jpg", "c.jpg", {}, "", 0, ""}};
  WriteColmapTextMatches(dir.File("m.txt"), pairs);
  const auto mback = ReadColmapTextMatches(dir.File("m.txt"));
  ASSERT_EQ(mback.size(), 2u);
  EXPECT_EQ(mback[0].matches, pairs[0].matches);
  EXPECT_TRUE(mback[1].matches.empty());
  EXPECT_EQ(mback[0].MatchLocation(1), dir.File("m.txt") + ":3");
}

TEST(ColmapTextFormat, AcceptsZeroDimensionalDescriptors) {
  testing::TempDir dir;
  std::ofstream(dir.File("a.txt")) << "2 0\n1 2 1 0\n3 4 1 0\n";
  const ImageFeatures f = ReadColmapTextFeatures(dir.File("a.txt"));
  EXPECT_EQ(f.keypoints.rows(), 2);
  EXPECT_EQ(f.descriptors.rows, 0);
}

TEST(ColmapTextFormat, NamesFileAndLineOfEveryMalformedInput) {
  testing::TempDir dir;
  auto features_error = [&](const std::string& text) {
    std::ofstream(dir.File("k.txt")) << text;
    return testing::ErrorOf<InputFileError>([&] { ReadColmapTextFeatures(dir.File("k.txt")); });
  };
  EXPECT_NE(features_error("").find("k.txt: empty"), std::string::npos);
  EXPECT_NE(features_error("x y\n").find("k.txt:1: expected the header"), std::string::npos);
  EXPECT_NE(features_error("2 1\n1 2 1 0 5\n").find("truncated"), std::string::npos);
  // A header promising more than the file can hold is refused before its keypoints are allocated (found by the
  // fuzzer: "992999 99994" reserved 99 GB).
  EXPECT_NE(features_error("992999 99994\n1").find("more than its 14 bytes can hold"), std::string::npos);
  EXPECT_NE(features_error("1 1\n1 2 1 0\n").find("k.txt:2: keypoint line has 4 values, expected 5"),
            std::string::npos);
  EXPECT_NE(features_error("1 0\nnan 2 1 0\n").find("k.txt:2: 'nan' is not a finite number"), std::string::npos);
  EXPECT_NE(features_error("1 1\n1 2 1 0 300\n").find("k.txt:2: descriptor value '300'"), std::string::npos);
  EXPECT_NE(features_error("1 0\n1 2 1 0\n5 5 1 0\n").find("k.txt:3: more keypoint lines"), std::string::npos);

  auto matches_error = [&](const std::string& text) {
    std::ofstream(dir.File("m.txt")) << text;
    return testing::ErrorOf<InputFileError>([&] { ReadColmapTextMatches(dir.File("m.txt")); });
  };
  EXPECT_NE(matches_error("a b c\n").find("m.txt:1: expected a pair header"), std::string::npos);
  EXPECT_NE(matches_error("a b\n1 2\n1 x\n").find("m.txt:3: expected a match line"), std::string::npos);
  EXPECT_NE(matches_error("a b\n-1 2\n").find("m.txt:2"), std::string::npos);
}

TEST(ColmapTextFormat, ValidationNamesTheBadMatchLine) {
  testing::TempDir dir;
  std::ofstream(dir.File("m.txt")) << "a b\n0 0\n1 9\n\n";
  ImportData data;
  data.features["a"].keypoints = Keypoints{2, {1, 1, 2, 2}};
  data.features["b"].keypoints = Keypoints{2, {1, 1, 2, 2}};
  data.pairs = ReadColmapTextMatches(dir.File("m.txt"));
  const std::string out_of_range = testing::ErrorOf<InputFileError>([&] { ValidateImportData(data); });
  EXPECT_NE(out_of_range.find("m.txt:3: match 1 (1, 9) is out of range"), std::string::npos) << out_of_range;

  std::ofstream(dir.File("m.txt")) << "a b\n0 0\n1 0\n\n";
  data.pairs = ReadColmapTextMatches(dir.File("m.txt"));
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] {
              ValidateImportData(data);
            }).find("m.txt:3: match 1 (1, 0) is a duplicate"),
            std::string::npos);

  std::ofstream(dir.File("m.txt")) << "a b\n0 0\n\nb a\n1 1\n\n";
  data.pairs = ReadColmapTextMatches(dir.File("m.txt"));
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] { ValidateImportData(data); }).find("listed twice"),
            std::string::npos);

  std::ofstream(dir.File("m.txt")) << "a zz\n0 0\n";
  data.pairs = ReadColmapTextMatches(dir.File("m.txt"));
  EXPECT_NE(testing::ErrorOf<InputFileError>([&] { ValidateImportData(data); }).find("unknown image 'zz'"),
            std::string::npos);
}

}  // namespace
}  // namespace superncn
