#include "colmap_plugin/match_pipeline.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "colmap_plugin/match_pipeline_flags.h"

namespace superncn {
namespace {

MatchPipelineOptions ValidOptions() {
  MatchPipelineOptions o;
  o.import.database_path = "db.db";
  o.import.image_path = "images";
  return o;
}

// Check() names the field at fault; the end-to-end tests (tests/match_e2e_test.cc) run the pipeline itself.
void ExpectRefused(const MatchPipelineOptions& o, const std::string& fragment) {
  try {
    o.Check();
    ADD_FAILURE() << "accepted; expected an error naming " << fragment;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(MatchPipelineOptions, RefusesWhatItWouldIgnoreOrCannotRun) {
  EXPECT_NO_THROW(ValidOptions().Check());
  MatchPipelineOptions o = ValidOptions();
  o.import.database_path.clear();
  ExpectRefused(o, "--database_path");
  o = ValidOptions();
  o.import.reconstruct = true;
  ExpectRefused(o, "--output_path");
  o = ValidOptions();
  o.import.colmap_threads = 0;
  ExpectRefused(o, "--colmap_threads");
  // colmap_threads sets the verification's threads, so another value there would be silently replaced.
  o = ValidOptions();
  o.import.verification.num_threads = 4;
  ExpectRefused(o, "colmap_threads");
  o = ValidOptions();
  o.import.colmap_threads = -1;
  EXPECT_NO_THROW(o.Check());
  o = ValidOptions();
  o.matcher.keypoint_nms_radius = 9;
  ExpectRefused(o, "keypoint_nms_radius");
  o = ValidOptions();
  o.stage = PipelineStage::kRefine;
  o.refinement.enabled = false;
  ExpectRefused(o, "--stage refine needs --refine_keypoints 1");
  o = ValidOptions();
  o.refinement.enabled = true;
  o.refinement.feature_stride = 3;
  ExpectRefused(o, "feature_stride");
  o = ValidOptions();
  o.refined_features_path = o.MatchesPath();
  ExpectRefused(o, "--refined_features_path must differ");
  o = ValidOptions();
  o.feature_cache_size = 1;
  ExpectRefused(o, "--feature_cache_size");
  o = ValidOptions();
  o.workers = 0;
  ExpectRefused(o, "--workers must be in [1, 256]");
  o = ValidOptions();
  o.matches_path = o.FeaturesPath();
  ExpectRefused(o, "must differ");
}

// The choice flags parse to the enums, and a typo fails at parse time, naming the flag and the valid names.
TEST(MatchPipelineOptions, ChoiceFlagsParseToTheirEnumsAndRefuseTypos) {
  auto parse = [](std::vector<std::string> args, MatchPipelineOptions* o) {
    CLI::App app;
    AddMatchPipelineFlags(&app, o);
    args.insert(args.begin(), {"superncn_colmap_match", "--database_path", "db.db", "--image_path", "images"});
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    app.parse(static_cast<int>(argv.size()), argv.data());
  };
  MatchPipelineOptions o;
  parse({"--stage", "refine", "--pairing", "retrieval", "--retrieval_pooling", "max", "--keypoint_subpixel", "centroid",
         "--consensus", "dense"},
        &o);
  EXPECT_EQ(o.stage, PipelineStage::kRefine);
  EXPECT_EQ(o.pairing, ImagePairing::kRetrieval);
  EXPECT_EQ(o.retrieval_pooling, GlobalPooling::kMax);
  EXPECT_EQ(o.matcher.keypoint_subpixel, SubpixelMethod::kCentroid);
  EXPECT_EQ(o.matcher.consensus, ConsensusMode::kDense);
  // The old spelling of --keypoint_subpixel still works for one release, with a warning.
  MatchPipelineOptions old;
  ::testing::internal::CaptureStderr();
  parse({"--keypoint_refinement", "parabola"}, &old);
  const std::string warned = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(old.matcher.keypoint_subpixel, SubpixelMethod::kParabola);
  EXPECT_NE(warned.find("--keypoint_refinement is deprecated and goes in the next release: use --keypoint_subpixel"),
            std::string::npos)
      << warned;
  MatchPipelineOptions numbered;
  EXPECT_THROW(parse({"--pairing", "2"}, &numbered), CLI::ParseError);  // names only, not the enum's numbers
  for (const std::string flag :
       {"--stage", "--pairing", "--retrieval_pooling", "--keypoint_subpixel", "--keypoint_refinement"}) {
    MatchPipelineOptions typo;
    try {
      parse({flag, "vocab_tree"}, &typo);
      ADD_FAILURE() << flag << " accepted a typo";
    } catch (const CLI::ParseError& e) {
      EXPECT_NE(std::string(e.what()).find(flag), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("vocab_tree"), std::string::npos) << e.what();
    }
  }
  for (const auto& [name, stage] : PipelineStageChoices())
    EXPECT_EQ(ParsePipelineStage(PipelineStageName(stage)), stage);
  for (const auto& [name, pairing] : ImagePairingChoices()) EXPECT_EQ(ParseImagePairing(name), pairing);
  try {
    ParseImagePairing("vocab_tree");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("exhaustive, sequential, retrieval"), std::string::npos) << e.what();
  }
}

TEST(MatchPipelineOptions, TheFilesLieBesideTheDatabaseUnlessNamed) {
  MatchPipelineOptions o = ValidOptions();
  o.import.database_path = "/data/run/scene.db";
  EXPECT_EQ(o.FeaturesPath(), "/data/run/scene.features.h5");
  EXPECT_EQ(o.MatchesPath(), "/data/run/scene.matches.h5");
  EXPECT_EQ(o.RefinedFeaturesPath(), "/data/run/scene.refined.h5");
  o.features_path = "/shared/features.h5";
  EXPECT_EQ(o.FeaturesPath(), "/shared/features.h5");
}

}  // namespace
}  // namespace superncn
