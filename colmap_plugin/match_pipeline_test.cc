#include "colmap_plugin/match_pipeline.h"

#include <gtest/gtest.h>

#include <string>

namespace superncn {
namespace {

MatchPipelineOptions ValidOptions() {
  MatchPipelineOptions o;
  o.database_path = "db.db";
  o.image_path = "images";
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
  EXPECT_TRUE(ValidOptions().Check());
  MatchPipelineOptions o = ValidOptions();
  o.database_path.clear();
  ExpectRefused(o, "--database_path");
  o = ValidOptions();
  o.pairing = "vocab_tree";
  ExpectRefused(o, "vocab_tree");
  o = ValidOptions();
  o.reconstruct = true;
  ExpectRefused(o, "--output_path");
  o = ValidOptions();
  o.colmap_threads = 0;
  ExpectRefused(o, "--colmap_threads");
  // colmap_threads sets the verification's threads, so another value there would be silently replaced.
  o = ValidOptions();
  o.verification.num_threads = 4;
  ExpectRefused(o, "colmap_threads");
  o = ValidOptions();
  o.colmap_threads = -1;
  EXPECT_TRUE(o.Check());
  o = ValidOptions();
  o.matcher.keypoint_nms_radius = 9;
  ExpectRefused(o, "keypoint_nms_radius");
}

}  // namespace
}  // namespace superncn
