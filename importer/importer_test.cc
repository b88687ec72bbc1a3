#include "importer/importer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "colmap_db/database.h"
#include "colmap_db/writer_lock.h"
#include "formats/colmap_text_format.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

// Three small images with keypoint files and a match list, without verification.
class ImporterTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::filesystem::create_directories(dir_.File("images"));
    for (const char* name : {"a.png", "b.png", "c.png"}) {
      cv::imwrite(dir_.File(std::string("images/") + name), cv::Mat(48, 64, CV_8UC1, cv::Scalar(100)));
      ImageFeatures f;
      f.keypoints = Keypoints{4, {1.5f, 2.5f, 1, 0, 10.5f, 20.5f, 1, 0, 30.5f, 40.5f, 1, 0}};
      WriteColmapTextFeatures(dir_.File(std::string("kp/") + name + ".txt"), f);
    }
    WriteMatches("a.png b.png\n0 0\n1 1\n\nb.png c.png\n2 2\n\n");
    options_.database_path = dir_.File("db.db");
    options_.image_path = dir_.File("images");
    options_.keypoints_dir = dir_.File("kp");
    options_.matches_path = dir_.File("matches.txt");
    options_.skip_verification = true;
  }
  void WriteMatches(const std::string& text) { std::ofstream(dir_.File("matches.txt")) << text; }
  // RunImport must fail with an error holding `fragment`, before it creates the database.
  void ExpectRefusedBeforeCreating(const std::string& fragment) {
    try {
      RunImport(options_);
      ADD_FAILURE() << "accepted; expected an error naming " << fragment;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_FALSE(std::filesystem::exists(options_.database_path));
  }
  std::string DbBytes() { return testing::ReadFileBytes(options_.database_path); }

  testing::TempDir dir_;
  ImportOptions options_;
};

TEST_F(ImporterTest, ImportsAndARerunChangesNothing) {
  const ImportSummary s = RunImport(options_);
  EXPECT_EQ(s.images_added, 3);
  EXPECT_EQ(s.pairs_written, 2);
  EXPECT_EQ(s.matches_written, 3u);
  const std::string before = DbBytes();
  const ImportSummary again = RunImport(options_);
  EXPECT_EQ(again.images_added, 0);
  EXPECT_EQ(again.keypoints_unchanged, 3);
  EXPECT_EQ(again.pairs_skipped, 2);
  EXPECT_EQ(DbBytes(), before);
  Database db = Database::Open(options_.database_path, Database::Mode::kReadOnly);
  const auto a = db.ReadImageWithName("a.png"), b = db.ReadImageWithName("b.png");
  EXPECT_EQ(db.ReadMatches(a->image_id, b->image_id), (FeatureMatches{{0, 0}, {1, 1}}));
  EXPECT_NEAR(db.ReadKeypoints(a->image_id).data[4], 10.5f, 0);
}

TEST_F(ImporterTest, BadInputLeavesTheDatabaseByteIdentical) {
  RunImport(options_);
  const std::string before = DbBytes();
  const std::vector<std::pair<std::string, std::string>> bad_inputs = {
      {"a.png c.png\n0 5\n\n", "out of range"},
      {"a.png c.png\n0 1\n0 2\n\n", "duplicate correspondence"},
      {"a.png zz.png\n0 1\n\n", "unknown image 'zz.png'"},
      {"a.png c.png\n0 x\n", "matches.txt:2"},
  };
  for (const auto& [text, expected] : bad_inputs) {
    WriteMatches(text);
    try {
      RunImport(options_);
      ADD_FAILURE() << "accepted: " << text;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
    EXPECT_EQ(DbBytes(), before) << text;
  }
  // Changed keypoints of an image already in the database: refused without --overwrite.
  WriteMatches("a.png c.png\n0 1\n\n");
  ImageFeatures f;
  f.keypoints = Keypoints{4, {5.5f, 5.5f, 1, 0}};
  WriteColmapTextFeatures(dir_.File("kp/a.png.txt"), f);
  EXPECT_THROW(RunImport(options_), DatabaseError);
  EXPECT_EQ(DbBytes(), before);
  // A keypoint outside the image.
  f.keypoints = Keypoints{4, {500.5f, 5.5f, 1, 0}};
  WriteColmapTextFeatures(dir_.File("kp/a.png.txt"), f);
  EXPECT_THROW(RunImport(options_), InputFileError);
  EXPECT_EQ(DbBytes(), before);
}

TEST_F(ImporterTest, BadInputCreatesNoDatabase) {
  WriteMatches("a.png c.png\n0 9\n\n");
  EXPECT_THROW(RunImport(options_), InputFileError);
  EXPECT_FALSE(std::filesystem::exists(options_.database_path));
}

// Issue 21, cases 2, 3 and 6 on the import path: what verification needs is checked before the first write, and a
// second writer is refused.
TEST_F(ImporterTest, WhatVerificationNeedsIsCheckedBeforeTheFirstWrite) {
  options_.skip_verification = false;
  options_.colmap_path = dir_.File("no_such_colmap");
  ExpectRefusedBeforeCreating("no_such_colmap");
  // A name with a space cannot go into COLMAP's pairs list.
  std::filesystem::rename(dir_.File("images/c.png"), dir_.File("images/c c.png"));
  std::filesystem::rename(dir_.File("kp/c.png.txt"), dir_.File("kp/c c.png.txt"));
  WriteMatches("a.png b.png\n0 0\n\n");  // the match list itself splits on spaces: the image has keypoints only
  options_.colmap_path.clear();
  ExpectRefusedBeforeCreating("'c c.png' contains a space");
  // A leading '#' makes its pairs-list line a comment; a line break splits every text file COLMAP reads.
  std::filesystem::rename(dir_.File("images/c c.png"), dir_.File("images/#c.png"));
  std::filesystem::rename(dir_.File("kp/c c.png.txt"), dir_.File("kp/#c.png.txt"));
  ExpectRefusedBeforeCreating("'#c.png' starts with '#'");
  std::filesystem::rename(dir_.File("images/#c.png"), dir_.File("images/c\n.png"));
  std::filesystem::rename(dir_.File("kp/#c.png.txt"), dir_.File("kp/c\n.png.txt"));
  options_.skip_verification = true;
  ExpectRefusedBeforeCreating("'c?.png' contains a line break");
  options_.skip_verification = false;
  std::filesystem::rename(dir_.File("images/c\n.png"), dir_.File("images/c c.png"));
  std::filesystem::rename(dir_.File("kp/c\n.png.txt"), dir_.File("kp/c c.png.txt"));
  // The one-writer lock: held here, the import is refused before writing.
  options_.skip_verification = true;
  RunImport(options_);
  const std::string before = DbBytes();
  {
    const DatabaseWriterLock held(options_.database_path);
    EXPECT_THROW(RunImport(options_), DatabaseError);
  }
  EXPECT_EQ(DbBytes(), before);
  EXPECT_FALSE(std::filesystem::exists(options_.database_path + ".lock"));
  // The lock follows the file, not its spelling: held through a symbolic link or a hard link, it still refuses.
  const std::string symbolic = dir_.File("symbolic.db"), hard = dir_.File("hard.db");
  std::filesystem::create_symlink(options_.database_path, symbolic);
  std::filesystem::create_hard_link(options_.database_path, hard);
  for (const std::string& other_name : {symbolic, hard}) {
    const DatabaseWriterLock held(other_name, /*lock_file_itself=*/true);
    EXPECT_THROW(RunImport(options_), DatabaseError) << other_name;
  }
  {
    const DatabaseWriterLock held(options_.database_path, /*lock_file_itself=*/true);
    for (const std::string& other_name : {symbolic, hard}) {
      ImportOptions through_link = options_;
      through_link.database_path = other_name;
      EXPECT_THROW(RunImport(through_link), DatabaseError) << other_name;
    }
  }
  EXPECT_EQ(DbBytes(), before);
}

// Rows written by an earlier run stay as they were when a later run verifies them: COLMAP's matches_importer empties
// the matches of the pairs below min_num_inliers it verifies; without --overwrite they are written back.
TEST_F(ImporterTest, VerificationLeavesTheRowsOfEarlierRunsAsTheyWere) {
  RunImport(options_);  // skip_verification: rows of 2 and 1 matches, no two-view geometry
  Database before = Database::Open(options_.database_path, Database::Mode::kReadOnly);
  const auto a = before.ReadImageWithName("a.png")->image_id, b = before.ReadImageWithName("b.png")->image_id;
  const auto c = before.ReadImageWithName("c.png")->image_id;
  const FeatureMatches ab = before.ReadMatches(a, b), bc = before.ReadMatches(b, c);
  ASSERT_EQ(ab.size(), 2u);
  ASSERT_EQ(bc.size(), 1u);
  options_.skip_verification = false;
  const ImportSummary verified = RunImport(options_);
  EXPECT_EQ(verified.pairs_skipped, 2);
  EXPECT_EQ(verified.pairs_written, 0);
  const Database after = Database::Open(options_.database_path, Database::Mode::kReadOnly);
  EXPECT_EQ(after.ReadMatches(a, b), ab);
  EXPECT_EQ(after.ReadMatches(b, c), bc);
  EXPECT_EQ(after.NumRows("two_view_geometries"), 2);  // COLMAP's verdict on each pair is kept
}

TEST_F(ImporterTest, OverwriteReplacesKeypointsAndTheirMatches) {
  RunImport(options_);
  ImageFeatures f;
  f.keypoints = Keypoints{4, {5.5f, 5.5f, 1, 0, 6.5f, 6.5f, 1, 0}};
  WriteColmapTextFeatures(dir_.File("kp/a.png.txt"), f);
  WriteMatches("a.png b.png\n1 0\n\n");
  options_.overwrite = true;
  const ImportSummary s = RunImport(options_);
  EXPECT_EQ(s.keypoints_written, 1);
  Database db = Database::Open(options_.database_path, Database::Mode::kReadOnly);
  const auto a = db.ReadImageWithName("a.png"), b = db.ReadImageWithName("b.png"), c = db.ReadImageWithName("c.png");
  EXPECT_EQ(db.ReadKeypoints(a->image_id).rows(), 2);
  EXPECT_EQ(db.ReadMatches(a->image_id, b->image_id), (FeatureMatches{{1, 0}}));
  // A pair not in this input and not touching a replaced image stays.
  EXPECT_TRUE(db.ExistsMatches(b->image_id, c->image_id));
}

}  // namespace
}  // namespace superncn
