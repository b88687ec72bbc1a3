// The shipped model's quality (issue 4's acceptance tests): these need the trained weights and fail on a model that
// does not match well. (The other end-to-end tests use random weights, so they test the plumbing, not the model.)
//  - Each of the first 5 held-out validation photos against a seeded homographic warp of itself: >= 200 matches,
//    >= 60 % of them within 3 px of the true position (the default model in one pass); v9 the same with 8 warps.
// (The reconstruction test is tests/trained_model_reconstruction_test.cc, in the default suite since it passes.)
#include <gtest/gtest.h>

#include <iostream>

#include "bench/eval_method.h"
#include "bench/homography_eval.h"
#include "colmap_plugin/presets.h"
#include "matcher/superncn_model.h"
#include "tests/test_support.h"
#include "util/image_files.h"

namespace superncn {
namespace {

// The warp test of `weights` with the matcher's defaults, or those of the preset named.
void ExpectHeldOutPhotosMatchTheirOwnWarp(const std::string& photos, const std::string& weights,
                                          const std::string& preset = "default") {
  // The held-out split is written by the trainer with paths relative to the repository root (../shared/data/...).
  const std::string prefix = "../shared/data/train/photos/";
  std::vector<std::string> paths;
  for (const auto& line : ReadImageList(testing::SourceDir() + "/models/superncn_validation_photos.txt")) {
    ASSERT_EQ(line.rfind(prefix, 0), 0u) << line;
    paths.push_back(photos + "/" + line.substr(prefix.size()));
    if (paths.size() == 5) break;
  }
  ASSERT_EQ(paths.size(), 5u);
  HomographyPairsOptions pairs_options;  // 640 px, seeded homographies
  const auto pairs = MakePhotoWarpPairs(paths, pairs_options, /*with_night=*/false);
  SuperNCNMatcherOptions matcher;
  KeypointAdjustmentOptions unused_refinement;
  ApplyMatchPreset(FindMatchPreset(preset), &matcher, &unused_refinement);
  matcher.max_image_size = pairs_options.max_image_size;
  auto method = MakeSuperNCNMethod("superncn", weights, matcher, /*use_nc=*/true);
  std::vector<HomographyPairResult> results;
  EvaluateHomography("validation photos vs warp", pairs, method.get(), &results);
  ASSERT_EQ(results.size(), 5u);
  for (const auto& r : results) {
    EXPECT_GE(r.num_matches, 200) << r.name;
    EXPECT_GE(r.precision_3, 0.6) << r.name << ": " << r.num_matches << " matches";
    // The numbers behind the verdict, passing or not, for the log (the model card quotes them).
    std::cout << r.name << ": " << r.num_matches << " matches, " << r.precision_3 << " within 3 px\n";
  }
}

TEST(TrainedModel, MatchesHeldOutPhotosAgainstTheirOwnWarpWithinThreePixels) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos");
  const std::string weights = DefaultWeightsPath();
  ASSERT_FALSE(weights.empty()) << "no shipped model found";
  ExpectHeldOutPhotosMatchTheirOwnWarp(photos, weights);
}

// The default model is v9 with a keypoint branch: every tensor of v9 but the keypoint decoder is the same (so its
// descriptors and NC are v9's); v9 itself passes the warp test with the earlier defaults (--preset adapted).
TEST(TrainedModel, TheDefaultModelIsV9WithABranchAndV9PassesTheWarpTestAdapted) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos");
  const std::string v9_path = ResolveWeightsPath("superncn_v9.pt");
  LoadedModel branch = LoadCheckpoint(DefaultWeightsPath()), v9 = LoadCheckpoint(v9_path);
  ASSERT_TRUE(branch.model->architecture().features.keypoint_branch);
  auto branch_tensors = branch.model->named_parameters();
  for (const auto& t : v9.model->named_parameters()) {
    if (t.key().find("keypoint_decoder.") != std::string::npos) continue;
    EXPECT_TRUE(torch::equal(t.value(), branch_tensors[t.key()])) << t.key();
  }
  auto branch_buffers = branch.model->named_buffers();
  for (const auto& t : v9.model->named_buffers()) {
    if (t.key().find("keypoint_decoder.") != std::string::npos) continue;
    EXPECT_TRUE(torch::equal(t.value(), branch_buffers[t.key()])) << t.key();
  }
  ExpectHeldOutPhotosMatchTheirOwnWarp(photos, v9_path, "adapted");
}

}  // namespace
}  // namespace superncn
