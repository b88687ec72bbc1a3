#include "colmap_plugin/feature_files.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "colmap_plugin/feature_adjustment.h"
#include "formats/h5_file.h"
#include "formats/hloc_h5_format.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

class FeatureFilesTest : public ::testing::Test {
 protected:
  static SuperNCNMatcherOptions SmallOptions() {
    SuperNCNMatcherOptions o;
    o.max_image_size = 160;
    o.keypoint_adaptation_warps = 0;
    o.num_threads = 1;
    return o;
  }
  static cv::Mat Texture(int seed, int w, int h) {
    cv::Mat small(h / 8, w / 8, CV_8UC1), image;
    cv::RNG(seed).fill(small, cv::RNG::UNIFORM, 0, 256);
    cv::resize(small, image, cv::Size(w, h), 0, 0, cv::INTER_CUBIC);
    return image;
  }
  FileStamp ExtractionStamp() const { return {matcher_.ModelFingerprint(), matcher_.options().ExtractionStamp()}; }
  FileStamp MatchingStamp() const { return {matcher_.ModelFingerprint(), matcher_.options().MatchingStamp()}; }

  testing::TempDir dir_;
  SuperNCNMatcher matcher_{SmallOptions(), "", /*allow_untrained=*/true};
};

TEST_F(FeatureFilesTest, MatchingFeaturesReadBackGivesTheInMemoryMatches) {
  // The shipped model on a real photo and a shifted crop of it: real matches to compare.
  SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
  ASSERT_FALSE(DefaultWeightsPath().empty()) << "models/" << kDefaultModelFile << " is missing";
  SuperNCNMatcher trained(SmallOptions(), DefaultWeightsPath(), false);
  const cv::Mat base = cv::imread(images + "/02928139_3448003521.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(base.empty());
  const cv::Mat shifted = base(cv::Rect(24, 16, base.cols - 48, base.rows - 32)).clone();
  const ExtractedFeatures a = trained.Extract(base), b = trained.Extract(shifted);
  const MatchedKeypoints in_memory = trained.Match(a, b);
  ASSERT_GT(in_memory.matches.size(), 50u);

  const std::string path = dir_.File("features.h5");
  const FileStamp stamp{trained.ModelFingerprint(), trained.options().ExtractionStamp()};
  {
    FeaturesFile file(path, stamp, /*writable=*/true);
    file.Write("a.png", SuperNCNMatcher::ToArrays(a));
    file.Write("dir/b.png", SuperNCNMatcher::ToArrays(b));
    EXPECT_NE(testing::ErrorOf([&] { file.Write("a.png", SuperNCNMatcher::ToArrays(a)); }).find("already written"),
              std::string::npos);
  }
  const FeaturesFile reopened(path, stamp, /*writable=*/false);
  EXPECT_EQ(reopened.names(), (std::set<std::string>{"a.png", "dir/b.png"}));
  const ExtractedFeatures ra = trained.FromArrays(reopened.Read("a.png"));
  const ExtractedFeatures rb = trained.FromArrays(reopened.Read("dir/b.png"));
  EXPECT_EQ(ra.keypoints, a.keypoints);  // exact: hloc's -0.5 and back is exact for these coordinates
  const MatchedKeypoints from_file = trained.Match(ra, rb);
  EXPECT_EQ(from_file.matches, in_memory.matches);
  EXPECT_EQ(from_file.scores, in_memory.scores);

  // hloc's reader takes both files as they are, in COLMAP's convention.
  MatchesFile matches(dir_.File("matches.h5"), {trained.ModelFingerprint(), trained.options().MatchingStamp()}, true);
  matches.Write("a.png", "dir/b.png", a.num_keypoints(), in_memory);
  EXPECT_TRUE(matches.Contains("dir/b.png", "a.png"));
  const ImportData hloc = ReadHlocH5(path, dir_.File("matches.h5"));
  EXPECT_EQ(hloc.features.at("dir/b.png").keypoints.data, b.keypoints);
  // SIFT's keypoints are in the list (the default), so the network's descriptors, which describe the first N only,
  // are not hloc's `descriptors`.
  ASSERT_GT(SuperNCNMatcher::ToArrays(a).sift_descriptors.size(), 0u);
  EXPECT_EQ(hloc.features.at("a.png").descriptors.rows, 0);
  ASSERT_EQ(hloc.pairs.size(), 1u);
  std::vector<std::pair<uint32_t, uint32_t>> read, expected = in_memory.matches;
  for (const FeatureMatch& m : hloc.pairs[0].matches) read.emplace_back(m.idx1, m.idx2);
  std::sort(expected.begin(), expected.end());  // matches0 is indexed by the first image's keypoint
  EXPECT_EQ(read, expected);
}

// The descriptors take two bytes a value in half precision and four in float32 (the default); both read back exactly.
TEST_F(FeatureFilesTest, DescriptorsAreStoredInTheirPrecisionAndReadBackExactly) {
  for (const DescriptorPrecision precision : {DescriptorPrecision::kFloat16, DescriptorPrecision::kFloat32}) {
    SuperNCNMatcherOptions o = SmallOptions();
    o.descriptor_precision = precision;
    SuperNCNMatcher matcher(o, "", /*allow_untrained=*/true);
    const FeatureArrays written = SuperNCNMatcher::ToArrays(matcher.Extract(Texture(5, 160, 120)));
    ASSERT_GT(written.num_network_keypoints(), 0);
    const std::string path = dir_.File(DescriptorPrecisionName(precision) + ".h5");
    const FileStamp stamp{matcher.ModelFingerprint(), o.ExtractionStamp()};
    FeaturesFile(path, stamp, /*writable=*/true).Write("a.png", written);
    const FeatureArrays read = FeaturesFile(path, stamp, /*writable=*/false).Read("a.png");
    EXPECT_EQ(read.merge_descriptors, written.merge_descriptors);
    EXPECT_EQ(read.descriptors_16, written.descriptors_16);
    const h5::Handle file = h5::OpenFile(path, false);
    for (const char* name : {"a.png/superncn_merge_descriptors", "a.png/superncn_descriptors_16"}) {
      const h5::Handle ds(H5Dopen2(file.get(), name, H5P_DEFAULT), H5Dclose);
      const h5::Handle type(H5Dget_type(ds.get()), H5Tclose);
      EXPECT_EQ(H5Tget_size(type.get()), precision == DescriptorPrecision::kFloat16 ? 2u : 4u) << name;
    }
  }
}

TEST_F(FeatureFilesTest, AFileOfAnotherModelOrOtherOptionsIsRefused) {
  const std::string path = dir_.File("features.h5");
  FeaturesFile(path, ExtractionStamp(), true)
      .Write("a.png", SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(2, 96, 96))));
  SuperNCNMatcherOptions other = SmallOptions();
  other.max_image_size = 320;
  const std::string e1 = testing::ErrorOf([&] {
    FeaturesFile(path, {matcher_.ModelFingerprint(), other.ExtractionStamp()}, true);
  });
  EXPECT_NE(e1.find("features.h5: made with other options (this run has 'max_image_size=320', the file "
                    "'max_image_size=160')"),
            std::string::npos)
      << e1;
  const std::string e2 = testing::ErrorOf([&] {
    FeaturesFile(path, {"superncn_v9.pt, fnv1a64 0", ExtractionStamp().options}, false);
  });
  EXPECT_NE(e2.find("made by another model"), std::string::npos) << e2;
  // A matches file is not a features file, and a file that is not HDF5 is named as such.
  MatchesFile(dir_.File("m.h5"), MatchingStamp(), true).Write("a.png", "b.png", 1, MatchedKeypoints{});
  EXPECT_NE(
      testing::ErrorOf([&] { FeaturesFile(dir_.File("m.h5"), ExtractionStamp(), true); }).find("m.h5: not a file of"),
      std::string::npos);
  std::ofstream(dir_.File("junk.h5")) << "junk";
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(dir_.File("junk.h5"), ExtractionStamp(), true);
            }).find("junk.h5: not an HDF5 file"),
            std::string::npos);
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(dir_.File("none.h5"), ExtractionStamp(), false);
            }).find("none.h5: no such file"),
            std::string::npos);
}

// A refined file's entry holds the keypoints alone: they read back as written, from it and from a full entry, and
// asking it for the features says what it is.
TEST_F(FeatureFilesTest, AKeypointsEntryHoldsTheKeypointsAlone) {
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(4, 96, 64)));
  const std::string full_path = dir_.File("features.h5"), path = dir_.File("refined.h5");
  FeaturesFile(full_path, ExtractionStamp(), true).Write("a.png", arrays);
  const FeatureArrays from_full = FeaturesFile(full_path, ExtractionStamp(), false).ReadKeypoints("a.png");
  FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("a.png", from_full);
  const FeaturesFile refined(path, ExtractionStamp(), false);
  const FeatureArrays back = refined.ReadKeypoints("a.png");
  for (const FeatureArrays* f : {&from_full, &back}) {
    EXPECT_EQ(f->keypoints, arrays.keypoints);
    EXPECT_EQ(f->scores, arrays.scores);
    EXPECT_EQ(f->network_xy, arrays.network_xy);
    EXPECT_EQ(f->cell, arrays.cell);
    EXPECT_EQ(f->transform.net_width, arrays.transform.net_width);
    EXPECT_TRUE(f->descriptors_16.empty() && f->merge_descriptors.empty());
  }
  EXPECT_NE(testing::ErrorOf([&] { refined.Read("a.png"); }).find("refined.h5:/a.png: holds the keypoints alone"),
            std::string::npos);
  EXPECT_LT(std::filesystem::file_size(path), std::filesystem::file_size(full_path) / 2);
  FeatureArrays outside = back;
  outside.keypoints[0] = -5.0f;
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("b.png", outside);
            }).find("refined.h5:/b.png: keypoint 0"),
            std::string::npos);
}

// A refined entry keeps the features at the keypoints the refinement moved: they read back as written, none moved
// reads back recorded and empty, an entry without them (and a features file's entry) unrecorded, and indices that
// do not fit are refused before anything is written.
TEST_F(FeatureFilesTest, ARefinedEntryKeepsTheMovedKeypointsFeatures) {
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(5, 96, 64)));
  ASSERT_GE(arrays.cell.size(), 3u);
  const std::string path = dir_.File("refined.h5");
  MovedKeypointFeatures moved;
  moved.stride = 2;
  moved.channels = 64;
  moved.keypoints = {0, 2};
  for (int k = 0; k < 2 * 64; ++k) moved.values.push_back(0.01f * static_cast<float>(k));
  MovedKeypointFeatures none;
  none.stride = 2;
  FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("a.png", arrays, moved);
  FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("b.png", arrays, none);
  FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("c.png", arrays);
  const FeaturesFile file(path, ExtractionStamp(), false);
  const MovedKeypointFeatures back = file.ReadMovedKeypointFeatures("a.png");
  EXPECT_EQ(back.stride, 2);
  EXPECT_EQ(back.channels, 64);
  EXPECT_EQ(back.keypoints, moved.keypoints);
  EXPECT_EQ(back.values, moved.values);
  EXPECT_TRUE(file.ReadMovedKeypointFeatures("b.png").recorded());
  EXPECT_TRUE(file.ReadMovedKeypointFeatures("b.png").keypoints.empty());
  EXPECT_FALSE(file.ReadMovedKeypointFeatures("c.png").recorded());
  EXPECT_EQ(file.ReadKeypoints("a.png").network_xy, arrays.network_xy);
  KeypointFeatures sampled;
  sampled.stride = 2;
  sampled.channels = 64;
  sampled.values.assign(arrays.cell.size() * 64, 0.5f);
  const std::string features = dir_.File("features.h5");
  FeaturesFile(features, ExtractionStamp(), true).Write("a.png", arrays, "", sampled);
  EXPECT_FALSE(FeaturesFile(features, ExtractionStamp(), false).ReadMovedKeypointFeatures("a.png").recorded());
  // A keypoint beyond the entry's: refused naming the entry, the file as it was.
  moved.keypoints.back() = static_cast<uint32_t>(arrays.cell.size());
  const auto bytes = testing::ReadFileBytes(path);
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(path, ExtractionStamp(), true).WriteKeypoints("d.png", arrays, moved);
            }).find("refined.h5:/d.png: moved keypoint"),
            std::string::npos);
  EXPECT_EQ(testing::ReadFileBytes(path), bytes);
}

TEST_F(FeatureFilesTest, KeypointFeaturesAreStoredBesideTheFeaturesAndRefusedWhenTheyDoNotFit) {
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(6, 96, 64)));
  const std::string path = dir_.File("features.h5");
  KeypointFeatures sampled;
  sampled.stride = 2;
  sampled.channels = 64;
  for (size_t k = 0; k < arrays.cell.size() * 64; ++k) sampled.values.push_back(0.001f * static_cast<float>(k));
  FeaturesFile(path, ExtractionStamp(), true).Write("a.png", arrays, "", sampled);
  FeaturesFile(path, ExtractionStamp(), true).Write("b.png", arrays);
  const FeaturesFile file(path, ExtractionStamp(), false);
  const KeypointFeatures back = file.ReadKeypointFeatures("a.png");
  EXPECT_EQ(back.stride, 2);
  EXPECT_EQ(back.channels, 64);
  EXPECT_EQ(back.values, sampled.values);
  EXPECT_TRUE(file.ReadKeypointFeatures("b.png").empty());
  EXPECT_EQ(file.Read("a.png").network_xy, arrays.network_xy);
  // One value short: refused naming the entry, before anything is written.
  sampled.values.pop_back();
  const auto bytes = testing::ReadFileBytes(path);
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(path, ExtractionStamp(), true).Write("c.png", arrays, "", sampled);
            }).find("features.h5:/c.png: "),
            std::string::npos);
  EXPECT_EQ(testing::ReadFileBytes(path), bytes);
}

TEST_F(FeatureFilesTest, KeypointWindowsAreStoredInHalfPrecisionAndReadBackExactly) {
  DenseFeatures dense;
  const FeatureArrays arrays =
      SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(7, 96, 64), 1, /*dense_stride=*/2, &dense));
  const KeypointAdjustmentOptions refinement;
  const RefinementSamples samples = RefinementSamplesOf(dense, arrays, refinement);
  const KeypointPatches& windows = samples.patches;
  const KeypointFeatures& sampled = samples.keypoint_features;
  ASSERT_EQ(windows.size(), arrays.cell.size());
  const std::string path = dir_.File("features.h5");
  FeaturesFile(path, ExtractionStamp(), true).Write("a.png", arrays, "", sampled, windows);
  FeaturesFile(path, ExtractionStamp(), true).Write("b.png", arrays, "", sampled);
  const FeaturesFile file(path, ExtractionStamp(), false);
  const KeypointPatches back = file.ReadKeypointPatches("a.png");
  EXPECT_EQ(back.stride, windows.stride);
  EXPECT_EQ(back.channels, windows.channels);
  EXPECT_EQ(back.max_shift, windows.max_shift);
  EXPECT_EQ(back.map_width, windows.map_width);
  EXPECT_EQ(back.map_height, windows.map_height);
  EXPECT_EQ(back.window_width, windows.window_width);
  EXPECT_EQ(back.window_height, windows.window_height);
  EXPECT_EQ(back.origins, windows.origins);
  EXPECT_EQ(back.half_values, windows.half_values);
  EXPECT_TRUE(back.Cover(refinement.feature_stride, refinement.featuremetric.max_shift));
  EXPECT_TRUE(file.ReadKeypointPatches("b.png").empty());
  {  // Two bytes a value of a window: half precision.
    const h5::Handle h = h5::OpenFile(path, false);
    const h5::Handle ds(H5Dopen2(h.get(), "a.png/superncn_refinement_patches", H5P_DEFAULT), H5Dclose);
    const h5::Handle type(H5Dget_type(ds.get()), H5Tclose);
    EXPECT_EQ(H5Tget_size(type.get()), 2u);
  }
  // Windows without the keypoint features of their stride, or of another map, are refused before anything is
  // written.
  const auto bytes = testing::ReadFileBytes(path);
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(path, ExtractionStamp(), true).Write("c.png", arrays, "", {}, windows);
            }).find("features.h5:/c.png: keypoint windows need"),
            std::string::npos);
  KeypointPatches other_map = windows;
  other_map.map_width += 1;
  EXPECT_THROW(FeaturesFile(path, ExtractionStamp(), true).Write("c.png", arrays, "", sampled, other_map),
               std::invalid_argument);
  EXPECT_EQ(testing::ReadFileBytes(path), bytes);
}

TEST_F(FeatureFilesTest, AnEntryAKilledRunLeftUnfinishedIsDroppedAndWrittenAgain) {
  const std::string path = dir_.File("features.h5");
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(3, 96, 64)));
  FeaturesFile(path, ExtractionStamp(), true).Write("done.png", arrays);
  {  // what a kill between the datasets and the completion mark leaves
    h5::SilenceErrors silence;
    const h5::Handle file = h5::OpenFile(path, true);
    const h5::Handle g = h5::OpenOrCreateGroups(file.get(), "half/written.png");
    const float xy[2] = {1, 2};
    h5::WriteDataset(g.get(), "keypoints", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {1, 2}, xy);
  }
  EXPECT_EQ(FeaturesFile(path, ExtractionStamp(), false).names(), std::set<std::string>{"done.png"});
  FeaturesFile file(path, ExtractionStamp(), true);
  EXPECT_FALSE(file.Contains("half/written.png"));
  file.Write("half/written.png", arrays);
  EXPECT_EQ(FeaturesFile(path, ExtractionStamp(), false).Read("half/written.png").keypoints, arrays.keypoints);
  // hloc's reader sees no trace of the unfinished entry.
  MatchesFile m(dir_.File("m.h5"), MatchingStamp(), true);
  m.Write("done.png", "half/written.png", static_cast<int>(arrays.scores.size()), MatchedKeypoints{});
  EXPECT_EQ(ReadHlocH5(path, dir_.File("m.h5")).features.size(), 2u);
}

TEST_F(FeatureFilesTest, ALinkCycleOrASoftLinkIsRefusedAndTheFileLeftAsItWas) {
  const std::string path = dir_.File("features.h5");
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(3, 96, 64)));
  FeaturesFile(path, ExtractionStamp(), true).Write("sub/a.png", arrays);
  {  // sub/again -> sub: every walk of the file once recursed until the stack overflowed
    h5::SilenceErrors silence;
    const h5::Handle file = h5::OpenFile(path, true);
    const h5::Handle sub = h5::OpenGroup(file.get(), "sub");
    H5Lcreate_hard(sub.get(), ".", sub.get(), "again", H5P_DEFAULT, H5P_DEFAULT);
  }
  const std::string before = testing::ReadFileBytes(path);
  for (bool writable : {false, true}) {
    EXPECT_NE(testing::ErrorOf([&] {
                FeaturesFile(path, ExtractionStamp(), writable);
              }).find("features.h5:/sub/again: a group reached a second time"),
              std::string::npos);
  }
  EXPECT_EQ(testing::ReadFileBytes(path), before);
  {
    h5::SilenceErrors silence;
    const h5::Handle file = h5::OpenFile(path, true);
    H5Ldelete(file.get(), "sub/again", H5P_DEFAULT);
    H5Lcreate_soft("/sub", file.get(), "loop", H5P_DEFAULT, H5P_DEFAULT);
  }
  EXPECT_NE(testing::ErrorOf([&] {
              FeaturesFile(path, ExtractionStamp(), false);
            }).find("features.h5:/loop: a soft or external link"),
            std::string::npos);
}

// A file whose bytes were damaged (a disk or copy error: 4 KiB zeroed, as in issue 36's repro) is refused as
// damaged, by every stage and every mode, and left byte-identical: never "repaired" by deleting what cannot be read.
TEST_F(FeatureFilesTest, ADamagedFileIsRefusedAndNeverWrittenInto) {
  const std::string path = dir_.File("features.h5");
  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(3, 96, 64)));
  {
    FeaturesFile file(path, ExtractionStamp(), true);
    for (const std::string name : {"a.png", "b.png", "c.png"}) file.Write(name, arrays);
  }
  std::string bytes = testing::ReadFileBytes(path);
  ASSERT_GT(bytes.size(), 6144u);
  std::fill(bytes.begin() + 2048, bytes.begin() + 6144, '\0');
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  for (bool writable : {false, true}) {
    // The stages' open: listing (and, writable, dropping unfinished entries) must not take a damaged entry for an
    // unfinished one; it refuses the file, or lists every entry and leaves the bytes as they were.
    const std::string error = testing::ErrorOf([&] {
      FeaturesFile file(path, ExtractionStamp(), writable);
      EXPECT_EQ(testing::ReadFileBytes(path), bytes) << "writable " << writable;
      for (const std::string name : {"a.png", "b.png", "c.png"}) {
        EXPECT_TRUE(file.Contains(name)) << name << ", writable " << writable;
      }
      for (const std::string name : {"a.png", "b.png", "c.png"}) file.Read(name);
    });
    EXPECT_NE(error.find(path), std::string::npos) << "writable " << writable << ": " << error;
    EXPECT_EQ(testing::ReadFileBytes(path), bytes) << "writable " << writable;
  }
}

}  // namespace
}  // namespace superncn

namespace superncn {
namespace {

// Overwrites a float dataset of a features file entry with `values` (what a damaged or hand-edited file holds).
void OverwriteFloats(const std::string& path, const std::string& dataset, const std::vector<float>& values) {
  h5::SilenceErrors silence;
  const h5::Handle file = h5::OpenFile(path, /*writable=*/true);
  const h5::Handle ds(H5Dopen2(file.get(), dataset.c_str(), H5P_DEFAULT), H5Dclose);
  ASSERT_TRUE(ds.ok()) << dataset;
  ASSERT_GE(H5Dwrite(ds.get(), H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()), 0);
}

// A writable file that nothing is written to is never created, so a stage refused before its first entry leaves
// no file; damaged entries are refused where they are read, naming the file, the image and what is wrong.
TEST_F(FeatureFilesTest, NothingWrittenCreatesNoFileAndDamagedEntriesAreRefusedByName) {
  const std::string path = dir_.File("features.h5");
  {
    FeaturesFile file(path, ExtractionStamp(), /*writable=*/true);
    MatchesFile matches(dir_.File("matches.h5"), MatchingStamp(), /*writable=*/true);
  }
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_FALSE(std::filesystem::exists(dir_.File("matches.h5")));

  const FeatureArrays arrays = SuperNCNMatcher::ToArrays(matcher_.Extract(Texture(3, 160, 120)));
  ASSERT_GT(arrays.scores.size(), 4u);
  FeaturesFile file(path, ExtractionStamp(), /*writable=*/true);
  FeatureArrays nan = arrays;
  nan.keypoints[1] = std::nanf("");
  EXPECT_NE(testing::ErrorOf([&] { file.Write("a.png", nan); }).find(path + ":/a.png: keypoint 0"), std::string::npos);
  file.Write("a.png", arrays);
  const std::string good = testing::ReadFileBytes(path);

  const size_t n = arrays.scores.size();
  std::vector<float> outside(2 * n, 10.0f);
  outside[2] = 161.0f;  // keypoint 1 to the right of the 160 px image (hloc's convention: centres at integers)
  OverwriteFloats(path, "a.png/keypoints", outside);
  std::string error = testing::ErrorOf([&] { FeaturesFile(path, ExtractionStamp(), false).Read("a.png"); });
  EXPECT_NE(error.find(path + ":/a.png: keypoint 1 (161.5"), std::string::npos) << error;
  EXPECT_NE(error.find("not inside the 160x120 image"), std::string::npos) << error;

  { std::ofstream(path, std::ios::binary) << good; }
  std::vector<float> network(2 * n, std::nanf(""));
  OverwriteFloats(path, "a.png/superncn_network_xy", network);
  error = testing::ErrorOf([&] { FeaturesFile(path, ExtractionStamp(), false).Read("a.png"); });
  EXPECT_NE(error.find(path + ":/a.png: network position 0"), std::string::npos) << error;
}

}  // namespace
}  // namespace superncn
