// The staged pipeline's promises without the colmap binary (skip_verification), on the example's synthetic scene:
// a rerun writes nothing, a run over more images adds only theirs, and keypoints that differ from the stored ones
// are refused with the database untouched unless overwrite. The colmap binary's part is in tests/match_e2e_test.cc.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "colmap_plugin/database.h"
#include "colmap_plugin/match_pipeline.h"
#include "examples/synthetic_scene.h"
#include "importer/import_data.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

using testing::CountRows;
using testing::ReadFileBytes;

class MatchPipelineRun : public ::testing::Test {
 protected:
  void SetUp() override {
    SyntheticSceneOptions scene;
    scene.num_views = 4;
    scene.width = 320;
    scene.height = 240;
    scene.focal = 260;
    names_ = WriteSyntheticScene(RenderSyntheticScene(scene), dir_.File("images"));
  }
  // Small and quick: 320 px, no adaptation warps, no refinement; exhaustive pairs of `count` images.
  MatchPipelineOptions Options(int count) const {
    MatchPipelineOptions o;
    o.import.database_path = dir_.File("db.db");
    o.import.image_path = dir_.File("images");
    o.import.image_names.assign(names_.begin(), names_.begin() + count);
    o.import.skip_verification = true;
    o.matcher.max_image_size = 320;
    o.matcher.keypoint_adaptation_warps = 0;
    o.refinement.enabled = false;
    return o;
  }
  Keypoints KeypointsOf(const std::string& name) const {
    const Database database = Database::Open(dir_.File("db.db"), Database::Mode::kReadOnly);
    return database.ReadKeypoints(database.ReadImageWithName(name)->image_id);
  }
  testing::TempDir dir_;
  std::vector<std::string> names_;
};

TEST_F(MatchPipelineRun, ARerunWritesNothingAndMoreImagesAddOnlyTheirs) {
  const MatchPipelineSummary first = RunMatchPipeline(Options(3));
  EXPECT_EQ(first.images_extracted, 3);
  EXPECT_EQ(first.pairs_matched, 3);
  ASSERT_TRUE(first.import);
  EXPECT_EQ(first.import->pairs_written, 3);
  EXPECT_GT(first.num_matches, 30u);
  EXPECT_EQ(CountRows(dir_.File("db.db"), "matches"), 3);
  EXPECT_EQ(CountRows(dir_.File("db.db"), "two_view_geometries"), 0);  // verification skipped
  const std::string database = ReadFileBytes(dir_.File("db.db"));
  const std::string features = ReadFileBytes(Options(3).FeaturesPath());

  const MatchPipelineSummary again = RunMatchPipeline(Options(3));
  EXPECT_EQ(again.images_extracted, 0);
  EXPECT_EQ(again.images_in_file, 3);
  EXPECT_EQ(again.pairs_matched, 0);
  EXPECT_EQ(again.import->keypoints_written, 0);
  EXPECT_EQ(again.import->keypoints_unchanged, 3);
  EXPECT_EQ(again.import->pairs_written, 0);
  EXPECT_EQ(again.import->pairs_skipped, 3);
  EXPECT_EQ(ReadFileBytes(dir_.File("db.db")), database);
  EXPECT_EQ(ReadFileBytes(Options(3).FeaturesPath()), features);

  // A fourth image: its features and its three pairs are new; the three images and pairs before it are kept.
  const Keypoints before = KeypointsOf(names_[0]);
  const MatchPipelineSummary more = RunMatchPipeline(Options(4));
  EXPECT_EQ(more.images_extracted, 1);
  EXPECT_EQ(more.images_in_file, 3);
  EXPECT_EQ(more.pairs_matched, 3);
  EXPECT_EQ(more.pairs_in_file, 3);
  EXPECT_EQ(more.import->images_added, 1);
  EXPECT_EQ(more.import->pairs_written, 3);
  EXPECT_EQ(more.import->pairs_skipped, 3);
  EXPECT_EQ(CountRows(dir_.File("db.db"), "matches"), 6);
  EXPECT_EQ(KeypointsOf(names_[0]).data, before.data);
}

TEST_F(MatchPipelineRun, OtherKeypointsAreRefusedUntouchedUnlessOverwrite) {
  RunMatchPipeline(Options(3));
  const std::string database = ReadFileBytes(dir_.File("db.db"));
  const Keypoints before = KeypointsOf(names_[1]);
  // Other options give other keypoints; they go to their own files (a file refuses another stamp).
  MatchPipelineOptions other = Options(3);
  other.matcher.keypoint_nms_radius = 0;
  other.features_path = dir_.File("other.features.h5");
  other.matches_path = dir_.File("other.matches.h5");
  const std::string error = testing::ErrorOf([&] { RunMatchPipeline(other); });
  EXPECT_NE(error.find(names_[0]), std::string::npos) << error;
  EXPECT_NE(error.find("--overwrite"), std::string::npos) << error;
  EXPECT_EQ(ReadFileBytes(dir_.File("db.db")), database);

  other.import.overwrite = true;
  const MatchPipelineSummary replaced = RunMatchPipeline(other);
  EXPECT_EQ(replaced.import->keypoints_written, 3);
  EXPECT_EQ(replaced.import->pairs_written, 3);
  EXPECT_EQ(CountRows(dir_.File("db.db"), "matches"), 3);
  EXPECT_NE(KeypointsOf(names_[1]).data, before.data);
}

}  // namespace
}  // namespace superncn
