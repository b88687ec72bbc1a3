#include "matcher/superncn_matcher.h"

#include <c10/util/Half.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <set>
#include <utility>

#include "matcher/sift_features.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

cv::Mat Textured(int w, int h) {
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(80));
  std::mt19937 rng(1);
  std::uniform_int_distribution<int> x(0, w - 1), y(0, h - 1), c(0, 255);
  for (int i = 0; i < 80; ++i) cv::circle(img, {x(rng), y(rng)}, 5, cv::Scalar(c(rng)), cv::FILLED);
  return img;
}

// The shipped network answers a blank image with faint keypoints everywhere and strong ones along its zero-padded
// border; the flat-region floor leaves none, and keeps those of a textured image.
TEST(SuperNCNMatcher, ABlankImageHasNoKeypoints) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 320;
  o.keypoint_adaptation_warps = 0;
  SuperNCNMatcher matcher(o, DefaultWeightsPath(), false);
  const cv::Mat blank(240, 320, CV_8UC1, cv::Scalar(128));
  const ExtractedFeatures none = matcher.Extract(blank), some = matcher.Extract(Textured(320, 240));
  EXPECT_EQ(none.scores.size(), 0u);
  EXPECT_GT(some.scores.size(), 100u);
  EXPECT_TRUE(matcher.Match(none, some).matches.empty());  // an image without keypoints matches nothing, and fails not
  EXPECT_TRUE(matcher.Match(some, none).matches.empty());
  o.min_keypoint_contrast = 0;
  SuperNCNMatcher without_floor(o, DefaultWeightsPath(), false);
  EXPECT_GT(without_floor.Extract(blank).scores.size(), 100u);
}

// Half precision rounds the descriptors and nothing else: the keypoints are the same, each descriptor value is the
// float32 one's nearest half, and the matches of an image with its blurred copy barely move.
TEST(SuperNCNMatcher, HalfPrecisionDescriptorsAreTheNearestHalvesOfTheFloat32Ones) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 320;
  o.keypoint_adaptation_warps = 0;
  o.sift_max_features = 0;
  o.descriptor_precision = DescriptorPrecision::kFloat32;
  SuperNCNMatcher full(o, DefaultWeightsPath(), false);
  o.descriptor_precision = DescriptorPrecision::kFloat16;
  SuperNCNMatcher half(o, DefaultWeightsPath(), false);
  EXPECT_NE(full.options().ExtractionStamp(), half.options().ExtractionStamp());
  const cv::Mat image = Textured(320, 240);
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(3, 3), 0.8);
  const FeatureArrays f32 = SuperNCNMatcher::ToArrays(full.Extract(image));
  const FeatureArrays f16 = SuperNCNMatcher::ToArrays(half.Extract(image));
  EXPECT_EQ(f16.keypoints, f32.keypoints);
  EXPECT_EQ(f16.cell, f32.cell);
  ASSERT_EQ(f16.merge_descriptors.size(), f32.merge_descriptors.size());
  ASSERT_EQ(f16.descriptors_16.size(), f32.descriptors_16.size());
  size_t rounded = 0;
  for (const auto& [a, b] : {std::make_pair(&f32.merge_descriptors, &f16.merge_descriptors),
                             std::make_pair(&f32.descriptors_16, &f16.descriptors_16)}) {
    for (size_t i = 0; i < a->size(); ++i) {
      ASSERT_EQ((*b)[i], static_cast<float>(c10::Half((*a)[i]))) << i;
      rounded += (*b)[i] != (*a)[i];
    }
  }
  EXPECT_GT(rounded, f32.descriptors_16.size() / 2);  // the values did change
  const auto m32 = full.Match(full.Extract(image), full.Extract(blurred)).matches;
  const auto m16 = half.Match(half.Extract(image), half.Extract(blurred)).matches;
  const std::set<std::pair<uint32_t, uint32_t>> s32(m32.begin(), m32.end());
  size_t same = 0;
  for (const auto& m : m16) same += s32.count(m);
  ASSERT_GT(m32.size(), 100u);
  EXPECT_GT(static_cast<double>(same), 0.97 * static_cast<double>(m32.size()));
}

TEST(SuperNCNMatcher, RefusesAnUntrainedModelUnlessAllowed) {
  EXPECT_THROW(SuperNCNMatcher(SuperNCNMatcherOptions{}, "", false), std::invalid_argument);
  SuperNCNMatcherOptions bad;
  bad.max_image_size = 10;
  EXPECT_THROW(SuperNCNMatcher(bad, "", true), std::invalid_argument);
  bad = SuperNCNMatcherOptions{};
  bad.local_consistency.max_residual = -1;
  EXPECT_THROW(SuperNCNMatcher(bad, "", true), std::invalid_argument);
  bad = SuperNCNMatcherOptions{};
  bad.guided_min_similarity = std::nanf("");
  EXPECT_THROW(SuperNCNMatcher(bad, "", true), std::invalid_argument);
  bad = SuperNCNMatcherOptions{};
  bad.keypoint_adaptation_scale = 0;
  EXPECT_EQ(testing::ErrorOf([&] { bad.Check(); }),
            "SuperNCNMatcherOptions::keypoint_adaptation_scale must be in (0, 1]");
}

// A bare name that is no file here is the shipped model of that name; a path, or a file here, is left as it is.
TEST(ResolveWeightsPath, ABareNameFindsTheShippedModel) {
  const std::string shipped = ResolveWeightsPath("superncn_v9.pt");
  EXPECT_TRUE(std::filesystem::path(shipped).is_absolute()) << shipped;
  EXPECT_TRUE(std::filesystem::is_regular_file(shipped)) << shipped;
  EXPECT_EQ(std::filesystem::path(shipped).filename(), "superncn_v9.pt");
  EXPECT_EQ(ResolveWeightsPath("no_such_model.pt"), "no_such_model.pt");
  EXPECT_EQ(ResolveWeightsPath("some/dir/superncn_v9.pt"), "some/dir/superncn_v9.pt");
  EXPECT_EQ(ResolveWeightsPath(""), "");
  testing::TempDir dir;
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  { std::ofstream(dir.File("superncn_v9.pt")) << "a local file"; }
  EXPECT_EQ(ResolveWeightsPath("superncn_v9.pt"), "superncn_v9.pt");  // the file here wins
  std::filesystem::current_path(before);
}

// Smaller warps give other keypoints, so their features files carry it in the stamp; full-size warps' stamps (older
// files) stay as they were, and without warps the scale changes nothing.
TEST(SuperNCNMatcher, TheAdaptationScaleIsStampedWhereItChangesTheKeypoints) {
  SuperNCNMatcherOptions half;
  half.keypoint_adaptation_warps = 8;
  half.keypoint_adaptation_scale = 0.5;
  EXPECT_NE(half.ExtractionStamp().find("\nkeypoint_adaptation_scale=0.5\n"), std::string::npos);
  SuperNCNMatcherOptions full = half;
  full.keypoint_adaptation_scale = 1;
  EXPECT_EQ(full.ExtractionStamp().find("keypoint_adaptation_scale"), std::string::npos);
  half.keypoint_adaptation_warps = 0;
  SuperNCNMatcherOptions none;
  none.keypoint_adaptation_warps = 0;
  EXPECT_EQ(half.ExtractionStamp(), none.ExtractionStamp());
}

// A smoothed keypoint map (the default's) moves the keypoints, so its features files say so; an unsmoothed one's
// stamp (older files) is as it was, and a sigma out of range is refused naming the field.
TEST(SuperNCNMatcher, TheKeypointMapBlurMovesTheKeypointsAndIsStamped) {
  SuperNCNMatcherOptions sharp;
  sharp.max_image_size = 160;
  sharp.keypoint_map_blur = 0;
  sharp.sift_max_features = 0;
  SuperNCNMatcherOptions smooth = sharp;
  smooth.keypoint_map_blur = 1.5f;
  EXPECT_EQ(smooth.ExtractionStamp(), sharp.ExtractionStamp() + "keypoint_map_blur=1.5\n");
  EXPECT_EQ(sharp.ExtractionStamp().find("keypoint_map_blur"), std::string::npos);
  EXPECT_NE(SuperNCNMatcherOptions().ExtractionStamp().find("\nkeypoint_map_blur=1.5\n"), std::string::npos);
  SuperNCNMatcher sharp_matcher(sharp, "", true), smooth_matcher(smooth, "", true);
  const cv::Mat img = Textured(200, 150);
  const ExtractedFeatures a = sharp_matcher.Extract(img), b = smooth_matcher.Extract(img);
  ASSERT_GT(a.num_keypoints(), 0);
  ASSERT_GT(b.num_keypoints(), 0);
  EXPECT_NE(a.keypoints, b.keypoints);  // both models are seeded alike: only the map's smoothing differs
  smooth.keypoint_map_blur = -1;
  EXPECT_EQ(testing::ErrorOf([&] { smooth.Check(); }), "SuperNCNMatcherOptions::keypoint_map_blur must be in [0, 8]");
}

// Each choice parses from its name and prints back to it (stamps and flags use the names); a typo names the choices.
TEST(SuperNCNMatcher, ChoicesParseFromTheirNamesAndPrintBack) {
  for (const KeypointMode mode : {KeypointMode::kKeypoints, KeypointMode::kCellCentres}) {
    EXPECT_EQ(ParseKeypointMode(KeypointModeName(mode)), mode);
  }
  for (const MergeDescriptor d : {MergeDescriptor::kFine, MergeDescriptor::kCoarse}) {
    EXPECT_EQ(ParseMergeDescriptor(MergeDescriptorName(d)), d);
  }
  EXPECT_EQ(testing::ErrorOf([] { ParseKeypointMode("cells"); }),
            "keypoint mode 'cells': expected one of keypoints, cell_centres");
  EXPECT_EQ(testing::ErrorOf([] { ParseMergeDescriptor("1/8"); }),
            "merge descriptor '1/8': expected one of fine, coarse");
  SuperNCNMatcherOptions coarse;
  coarse.merge_descriptor = MergeDescriptor::kCoarse;
  EXPECT_NE(coarse.ExtractionStamp().find("merge_descriptor=coarse\n"), std::string::npos);
  EXPECT_NE(SuperNCNMatcherOptions().ExtractionStamp().find("keypoint_mode=keypoints\n"), std::string::npos);
}

TEST(SuperNCNMatcher, ConsensusModesParseStampAndBothRun) {
  EXPECT_EQ(ParseConsensusMode("dense"), ConsensusMode::kDense);
  EXPECT_EQ(ConsensusModeName(ParseConsensusMode("sparse")), "sparse");
  EXPECT_THROW(ParseConsensusMode("Sparse-NCNet"), std::invalid_argument);
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  o.consensus_neighbours = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.consensus_neighbours = 10;
  SuperNCNMatcherOptions dense = o;
  dense.consensus = ConsensusMode::kDense;
  EXPECT_NE(o.MatchingStamp(), dense.MatchingStamp());      // matches files of the two modes never mix
  EXPECT_EQ(o.ExtractionStamp(), dense.ExtractionStamp());  // but they share the features
  const cv::Mat img = Textured(200, 150);
  for (const SuperNCNMatcherOptions& options : {o, dense}) {
    SuperNCNMatcher matcher(options, "", true);
    const ExtractedFeatures f = matcher.Extract(img);
    const MatchedKeypoints m = matcher.Match(f, f);
    // Random NC weights blur the peaks, so only: both modes give mutual cell matches, at most one per cell.
    EXPECT_GT(m.num_cell_matches, 0) << ConsensusModeName(options.consensus);
    EXPECT_LE(m.num_cell_matches, 10 * 8);
  }
}

TEST(SuperNCNMatcher, ExtractsAFixedKeypointSetInColmapCoordinatesAndMatchesOneToOne) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  o.sift_max_features = 0;
  SuperNCNMatcher matcher(o, "", true);
  const cv::Mat img = Textured(200, 150);
  const ExtractedFeatures a = matcher.Extract(img), again = matcher.Extract(img);
  EXPECT_EQ(a.transform.net_width, 160);
  EXPECT_EQ(a.transform.net_height, 128);
  // The defaults (NMS radius 3) keep at most the paper's 4 per 16x16 cell (SIFT off: its keypoints would follow).
  EXPECT_GT(a.num_keypoints(), 0);
  EXPECT_LE(a.num_keypoints(), 4 * 10 * 8);
  EXPECT_EQ(a.keypoints, again.keypoints);  // deterministic: the same for every pair
  for (int i = 0; i < a.num_keypoints(); ++i) {
    EXPECT_GE(a.keypoints[2 * i], 0);
    EXPECT_LE(a.keypoints[2 * i], 200);
    EXPECT_GE(a.keypoints[2 * i + 1], 0);
    EXPECT_LE(a.keypoints[2 * i + 1], 150);
  }
  const MatchedKeypoints m = matcher.Match(a, again);
  EXPECT_GT(m.num_cell_matches, 0);
  std::set<uint32_t> used_a, used_b;
  for (const auto& [ia, ib] : m.matches) {
    EXPECT_TRUE(used_a.insert(ia).second);
    EXPECT_TRUE(used_b.insert(ib).second);
    EXPECT_LT(ia, static_cast<uint32_t>(a.num_keypoints()));
  }
  EXPECT_GT(matcher.stage_times().encoder, 0);
}

TEST(SuperNCNMatcher, MaskDropsTheKeypointsOnZeroPixelsAndKeepsTheRestWhole) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  o.sift_max_features = 0;  // the network's part; SiftKeypointsFollow... masks both
  SuperNCNMatcher matcher(o, "", true);
  const cv::Mat img = Textured(200, 150);
  const FeatureArrays all = SuperNCNMatcher::ToArrays(matcher.Extract(img));
  cv::Mat mask(150, 200, CV_8UC1, cv::Scalar(255));
  mask.colRange(0, 100).setTo(0);  // the left half: pixels 0..99, i.e. x in [0, 100)
  const FeatureArrays kept = KeepKeypointsInMask(all, mask, "mask.png");
  EXPECT_NO_THROW(kept.Check("kept"));
  size_t expected = 0;
  for (size_t i = 0, k = 0; i < all.scores.size(); ++i) {
    if (all.keypoints[2 * i] < 100) continue;
    ++expected;
    ASSERT_LT(k, kept.scores.size());
    EXPECT_EQ(kept.keypoints[2 * k], all.keypoints[2 * i]);
    EXPECT_EQ(kept.cell[k], all.cell[i]);
    EXPECT_EQ(kept.merge_descriptors[k * kept.merge_dim], all.merge_descriptors[i * all.merge_dim]);
    ++k;
  }
  EXPECT_EQ(kept.scores.size(), expected);
  EXPECT_GT(expected, 0u);
  EXPECT_LT(expected, all.scores.size());
  EXPECT_EQ(kept.descriptors_16, all.descriptors_16);  // NC still sees the whole image
  const ExtractedFeatures masked = matcher.FromArrays(kept);
  EXPECT_GT(matcher.Match(masked, masked).matches.size(), 0u);
  EXPECT_EQ(KeepKeypointsInMask(all, cv::Mat(150, 200, CV_8UC1, cv::Scalar(0)), "m").scores.size(), 0u);
  try {
    KeepKeypointsInMask(all, cv::Mat(100, 200, CV_8UC1, cv::Scalar(255)), "masks/a.jpg.png");
    ADD_FAILURE() << "a mask of another size was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "masks/a.jpg.png: mask is 200x100, its image 200x150");
  }
}

// With an EXIF orientation the network sees the upright photo: the keypoints are the upright image's, mapped into the
// stored grid.
TEST(SuperNCNMatcher, ExtractsTheUprightImageAndReturnsStoredGridKeypoints) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  SuperNCNMatcher matcher(o, "", true);
  const cv::Mat upright = Textured(200, 150);
  const ExtractedFeatures reference = matcher.Extract(upright);
  const int inverse[9] = {0, 1, 2, 3, 4, 5, 8, 7, 6};  // 6 and 8 (quarter turns) undo each other
  for (int orientation = 2; orientation <= 8; ++orientation) {
    const cv::Mat stored = ToUpright(upright, inverse[orientation]);
    ASSERT_EQ(cv::norm(ToUpright(stored, orientation), upright, cv::NORM_INF), 0) << orientation;
    const ExtractedFeatures f = matcher.Extract(stored, orientation);
    EXPECT_EQ(f.transform.original_width, stored.cols);
    EXPECT_EQ(f.transform.original_height, stored.rows);
    ASSERT_EQ(f.keypoints.size(), reference.keypoints.size()) << orientation;
    const FeatureArrays arrays = SuperNCNMatcher::ToArrays(f);
    ASSERT_GT(f.keypoints.size(), arrays.network_xy.size()) << "SIFT's keypoints follow the network's";
    for (size_t i = 0; i < f.keypoints.size(); i += 2) {
      // The network grid's positions map to the same stored-grid keypoints (what refined positions go through).
      if (i < arrays.network_xy.size()) {
        const cv::Point2d q =
            NetworkToStored(f.transform, orientation, {arrays.network_xy[i], arrays.network_xy[i + 1]});
        ASSERT_NEAR(f.keypoints[i], q.x, 1e-3) << orientation;
        ASSERT_NEAR(f.keypoints[i + 1], q.y, 1e-3) << orientation;
      }
      const cv::Point2d p =
          UprightToStored(orientation, stored.cols, stored.rows, {reference.keypoints[i], reference.keypoints[i + 1]});
      ASSERT_NEAR(f.keypoints[i], p.x, 1e-3) << orientation;
      ASSERT_NEAR(f.keypoints[i + 1], p.y, 1e-3) << orientation;
    }
  }
}

// The dense features of refinement: conv3 at 1/4 (or the 1/8 features), unit norm per pixel, of the upright image.
TEST(SuperNCNMatcher, DenseFeaturesAreUnitMapsOfTheUprightImage) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  SuperNCNMatcher matcher(o, "", true);
  const cv::Mat upright = Textured(200, 150);  // network 160 x 128 (rounded to 16)
  for (const int stride : {4, 8}) {
    const DenseFeatures d = matcher.ExtractDenseFeatures(upright, 1, stride);
    EXPECT_EQ(d.stride, stride);
    EXPECT_EQ(d.channels, 128);
    EXPECT_EQ(d.width, 160 / stride);
    EXPECT_EQ(d.height, 128 / stride);
    ASSERT_EQ(d.data.size(), static_cast<size_t>(d.width) * d.height * d.channels);
    for (int p = 0; p < d.width * d.height; p += 17) {
      double norm = 0;
      for (int c = 0; c < d.channels; ++c) norm += d.data[p * d.channels + c] * d.data[p * d.channels + c];
      EXPECT_NEAR(norm, 1.0, 1e-4);
    }
  }
  // Orientation 6 (a quarter turn): the map is the upright image's, so its shape is the upright one.
  const DenseFeatures turned = matcher.ExtractDenseFeatures(ToUpright(upright, 8), 6, 4);
  const DenseFeatures plain = matcher.ExtractDenseFeatures(upright, 1, 4);
  EXPECT_EQ(turned.data, plain.data);
  EXPECT_THROW(matcher.ExtractDenseFeatures(upright, 1, 3), std::invalid_argument);
}

TEST(SuperNCNMatcher, PaperSelectionKeepsFourPerCellAndAdaptationMovesThem) {
  SuperNCNMatcherOptions paper;
  paper.max_image_size = 160;
  paper.keypoint_adaptation_warps = 0;
  paper.keypoint_nms_radius = 0;
  paper.min_keypoint_contrast = 0;  // the paper places keypoints on the flat background too
  paper.sift_max_features = 0;      // the network's keypoints alone
  SuperNCNMatcherOptions adapted = paper;
  adapted.keypoint_adaptation_warps = 4;
  SuperNCNMatcher plain_matcher(paper, "", true), adapted_matcher(adapted, "", true);
  const cv::Mat img = Textured(200, 150);
  const ExtractedFeatures plain = plain_matcher.Extract(img), averaged = adapted_matcher.Extract(img);
  EXPECT_EQ(plain.num_keypoints(), 4 * 10 * 8);  // the quadrant argmax: one keypoint per 8x8 quadrant
  EXPECT_EQ(averaged.num_keypoints(), 4 * 10 * 8);
  // Both models are seeded alike, so only the averaged keypoint map can move the keypoints.
  EXPECT_NE(plain.keypoints, averaged.keypoints);
  EXPECT_EQ(averaged.keypoints, adapted_matcher.Extract(img).keypoints);
}

TEST(SuperNCNMatcher, MutualNearestAblationMatchesAnImageToItselfAtTheSameKeypoints) {
  SuperNCNMatcherOptions o;
  o.max_image_size = 160;
  SuperNCNMatcher matcher(o, "", true);
  cv::Mat noise(150, 200, CV_8UC1);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.5);
  const ExtractedFeatures a = matcher.Extract(noise);
  const MatchedKeypoints m = matcher.MatchMutualNearest(a, a);
  // Every descriptor of a noise image is distinct, so each keypoint's mutual nearest neighbour is itself.
  EXPECT_GT(m.matches.size(), static_cast<size_t>(a.num_keypoints() * 9 / 10));
  for (const auto& [ia, ib] : m.matches) EXPECT_EQ(ia, ib);
}

// The filter only removes matches, and keeps those an image-to-itself pair makes at the same keypoint (the identity
// map is locally affine); guided matching only adds, one-to-one. On the mutual-NN path: with random weights NC's
// cell matches mean nothing, while mutual NN of a blurred-noise image's descriptors pairs each keypoint with itself.
TEST(SuperNCNMatcher, LocalConsistencyOnlyFiltersAndGuidedMatchingOnlyAdds) {
  SuperNCNMatcherOptions paper, filter_only, shipped;
  paper.max_image_size = filter_only.max_image_size = shipped.max_image_size = 160;
  paper.local_consistency.max_residual = 0;
  filter_only.guided_min_similarity = 2;
  SuperNCNMatcher paper_matcher(paper, "", true), filter_matcher(filter_only, "", true), matcher(shipped, "", true);
  cv::Mat noise(150, 200, CV_8UC1);
  cv::randu(noise, 0, 255);
  cv::GaussianBlur(noise, noise, cv::Size(5, 5), 1.5);
  const ExtractedFeatures a = matcher.Extract(noise);
  const MatchedKeypoints merged = paper_matcher.MatchMutualNearest(a, a);
  const MatchedKeypoints filtered = filter_matcher.MatchMutualNearest(a, a);
  const MatchedKeypoints full = matcher.MatchMutualNearest(a, a);
  const std::set<std::pair<uint32_t, uint32_t>> merged_set(merged.matches.begin(), merged.matches.end());
  const std::set<std::pair<uint32_t, uint32_t>> full_set(full.matches.begin(), full.matches.end());
  size_t same_keypoint = 0;
  for (const auto& [ia, ib] : merged.matches) same_keypoint += ia == ib ? 1 : 0;
  ASSERT_GT(same_keypoint, 100u);
  size_t kept_same = 0;
  for (const auto& m : filtered.matches) {
    EXPECT_TRUE(merged_set.count(m)) << "the filter added a match";
    EXPECT_TRUE(full_set.count(m)) << "guided matching dropped a kept match";
    kept_same += m.first == m.second ? 1 : 0;
  }
  EXPECT_GE(kept_same, same_keypoint * 9 / 10);
  EXPECT_GE(full.matches.size(), filtered.matches.size());
  std::set<uint32_t> used_a, used_b;
  for (const auto& [ia, ib] : full.matches) {
    EXPECT_TRUE(used_a.insert(ia).second);
    EXPECT_TRUE(used_b.insert(ib).second);
  }
}

}  // namespace
}  // namespace superncn

namespace superncn {
namespace {

// SIFT beside the network: one keypoint list (the network's N, then SIFT's M), SIFT's matches indexed after the
// network's, the network's part exactly what it is without SIFT, and every array operation keeping both parts whole.
TEST(SuperNCNMatcher, SiftKeypointsFollowTheNetworksInOneListThroughMatchMaskAndArrays) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  const cv::Mat photo = cv::imread(photos + "/astronaut.jpg", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(photo.empty());
  cv::Mat turned;  // a quarter turn at 60 %: the network's consensus does not see it, SIFT does
  cv::resize(photo, turned, cv::Size(), 0.6, 0.6, cv::INTER_AREA);
  cv::rotate(turned, turned, cv::ROTATE_90_CLOCKWISE);
  SuperNCNMatcherOptions o;
  o.max_image_size = 320;
  o.keypoint_adaptation_warps = 0;
  o.sift_max_features = 0;
  SuperNCNMatcher plain(o, DefaultWeightsPath(), false);
  o.sift_max_features = 400;
  SuperNCNMatcher with_sift(o, DefaultWeightsPath(), false);
  EXPECT_EQ(o.ExtractionStamp(), plain.options().ExtractionStamp() + "sift_max_features=400\n");
  EXPECT_NE(o.MatchingStamp().find("sift_max_ratio=0.8\n"), std::string::npos);

  const ExtractedFeatures network_only = plain.Extract(photo);
  const ExtractedFeatures a = with_sift.Extract(photo), b = with_sift.Extract(turned);
  const FeatureArrays arrays_a = SuperNCNMatcher::ToArrays(a);
  const size_t n = arrays_a.num_network_keypoints(), m = a.scores.size() - n;
  ASSERT_EQ(n, network_only.scores.size());
  EXPECT_GT(m, 200u);
  EXPECT_LE(m, 400u);
  EXPECT_EQ(std::vector<float>(a.keypoints.begin(), a.keypoints.begin() + 2 * n), network_only.keypoints);
  EXPECT_EQ(arrays_a.sift_descriptors.size(), m * kSiftDimension);
  for (size_t i = n; i < a.scores.size(); ++i) {  // COLMAP's convention, inside the image
    ASSERT_GE(a.keypoints[2 * i], 0);
    ASSERT_LE(a.keypoints[2 * i], photo.cols);
    ASSERT_LE(a.keypoints[2 * i + 1], photo.rows);
  }

  const MatchedKeypoints matches = with_sift.Match(a, b);
  const size_t nb = SuperNCNMatcher::ToArrays(b).num_network_keypoints();
  int sift_matches = 0, sift_correct = 0;
  for (const auto& [ia, ib] : matches.matches) {
    ASSERT_LT(ia, a.scores.size());
    ASSERT_LT(ib, b.scores.size());
    ASSERT_EQ(ia >= n, ib >= nb) << "a match joins a network keypoint to a SIFT keypoint";
    if (ia < n) continue;
    ++sift_matches;
    // COLMAP's convention (corners): x' = w' - y * sy, y' = x * sx, w' the turned image's width.
    const double sx = static_cast<double>(turned.rows) / photo.cols, sy = static_cast<double>(turned.cols) / photo.rows;
    sift_correct += std::hypot(turned.cols - a.keypoints[2 * ia + 1] * sy - b.keypoints[2 * ib],
                               a.keypoints[2 * ia] * sx - b.keypoints[2 * ib + 1]) < 3.0;
  }
  EXPECT_GE(sift_correct, 40);
  EXPECT_GE(sift_correct, 0.8 * sift_matches) << sift_correct << " of " << sift_matches;
  EXPECT_EQ(matches.scores.size(), matches.matches.size());

  // Per pair the better model: on the quarter turn the network's consensus finds no model, so SIFT's set alone.
  SuperNCNMatcherOptions better = o;
  better.sift_combination = SiftCombination::kBetterModel;
  EXPECT_NE(better.MatchingStamp().find("sift_combination=better_model\n"), std::string::npos);
  SuperNCNMatcher with_better(better, DefaultWeightsPath(), false);
  const MatchedKeypoints chosen = with_better.Match(a, b);
  EXPECT_EQ(static_cast<int>(chosen.matches.size()), sift_matches);
  for (const auto& [ia, ib] : chosen.matches) ASSERT_GE(ia, n);
  EXPECT_EQ(ParseSiftCombination(SiftCombinationName(SiftCombination::kBetterModel)), SiftCombination::kBetterModel);
  EXPECT_THROW(ParseSiftCombination("both"), std::invalid_argument);

  // The arrays (the features file's content) give the same matches back.
  const MatchedKeypoints again =
      with_sift.Match(with_sift.FromArrays(arrays_a), with_sift.FromArrays(SuperNCNMatcher::ToArrays(b)));
  EXPECT_EQ(again.matches, matches.matches);

  // A mask keeps the keypoints of both parts on its non-zero pixels, each part with its own descriptors.
  cv::Mat mask(photo.size(), CV_8UC1, cv::Scalar(255));
  mask.colRange(0, photo.cols / 2).setTo(0);
  const FeatureArrays kept = KeepKeypointsInMask(arrays_a, mask, "mask.png");
  EXPECT_NO_THROW(kept.Check("kept"));
  const size_t kept_n = kept.num_network_keypoints(), kept_m = kept.scores.size() - kept_n;
  EXPECT_GT(kept_n, 0u);
  EXPECT_GT(kept_m, 0u);
  EXPECT_LT(kept_m, m);
  for (size_t i = 0; i < kept.scores.size(); ++i) ASSERT_GE(kept.keypoints[2 * i], photo.cols / 2);
  for (size_t i = 0, k = kept_n; i < m; ++i) {  // SIFT's part in order, descriptors with their keypoints
    if (arrays_a.keypoints[2 * (n + i)] < photo.cols / 2) continue;
    ASSERT_EQ(kept.keypoints[2 * k], arrays_a.keypoints[2 * (n + i)]);
    ASSERT_EQ(kept.sift_descriptors[(k - kept_n) * kSiftDimension + 7],
              arrays_a.sift_descriptors[i * kSiftDimension + 7]);
    ++k;
  }

  // Damaged arrays are refused naming the place.
  FeatureArrays bad = arrays_a;
  bad.sift_descriptors.resize(bad.sift_descriptors.size() - kSiftDimension);
  EXPECT_THROW(bad.Check("x.h5:/a.jpg"), std::invalid_argument);
  bad = arrays_a;
  bad.keypoints[2 * n] = std::nanf("");
  EXPECT_THROW(bad.Check("x.h5:/a.jpg"), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
