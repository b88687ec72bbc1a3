// The staged pipeline's promises without the colmap binary (skip_verification), on the example's synthetic scene:
// a rerun writes nothing, a run over more images adds only theirs, and keypoints that differ from the stored ones
// are refused with the database untouched unless overwrite. The colmap binary's part is in tests/match_e2e_test.cc.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "colmap_db/database.h"
#include "colmap_db/writer_lock.h"
#include "colmap_plugin/feature_files.h"
#include "colmap_plugin/match_pipeline.h"
#include "examples/synthetic_scene.h"
#include "formats/import_data.h"
#include "matcher/sift_features.h"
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

// A database the import would refuse is refused before the first stage file: junk, another program's SQLite file,
// an empty file, a folder, /dev/null, one held by another writer.
TEST_F(MatchPipelineRun, ADatabaseTheImportWouldRefuseIsRefusedBeforeAnyStageFile) {
  const std::string junk = dir_.File("junk.db"), other = dir_.File("other.db"), empty = dir_.File("empty.db");
  { std::ofstream(junk) << "junk\n"; }
  { std::ofstream created(empty); }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(other.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db, "CREATE TABLE notes(text TEXT);", nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  std::filesystem::create_directories(dir_.File("folder.db"));
  int run = 0;
  for (const std::string& path : {junk, other, empty, dir_.File("folder.db"), std::string("/dev/null")}) {
    MatchPipelineOptions o = Options(3);
    o.import.database_path = path;
    o.features_path = dir_.File("f" + std::to_string(++run) + ".h5");
    o.matches_path = dir_.File("m" + std::to_string(run) + ".h5");
    const std::string error = testing::ErrorOf([&] { RunMatchPipeline(o); });
    EXPECT_NE(error.find(path), std::string::npos) << path << ": " << error;
    EXPECT_FALSE(std::filesystem::exists(o.features_path)) << path;
  }
  EXPECT_EQ(ReadFileBytes(junk), "junk\n");
  RunMatchPipeline(Options(2));
  const std::string database = ReadFileBytes(dir_.File("db.db"));
  {
    const DatabaseWriterLock held(dir_.File("db.db"), /*lock_file_itself=*/true);
    MatchPipelineOptions o = Options(3);
    o.features_path = dir_.File("f.h5");
    o.matches_path = dir_.File("m.h5");
    EXPECT_THROW(RunMatchPipeline(o), DatabaseError);
    EXPECT_FALSE(std::filesystem::exists(o.features_path));
  }
  EXPECT_EQ(ReadFileBytes(dir_.File("db.db")), database);
}

// Issue 36's other cases of a database the import would refuse: a truncated one, and --single_camera with two image
// sizes; each refused before the first stage file, the database as it was.
TEST_F(MatchPipelineRun, ATruncatedDatabaseOrOneCameraForTwoSizesIsRefusedBeforeAnyStageFile) {
  RunMatchPipeline(Options(2));
  const std::string whole = ReadFileBytes(dir_.File("db.db"));
  const std::string truncated = dir_.File("truncated.db");
  std::ofstream(truncated, std::ios::binary) << whole.substr(0, whole.size() / 2);
  MatchPipelineOptions o = Options(3);
  o.import.database_path = truncated;
  o.features_path = dir_.File("t.features.h5");
  EXPECT_NE(testing::ErrorOf([&] { RunMatchPipeline(o); }).find(truncated), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(o.features_path));
  EXPECT_EQ(ReadFileBytes(truncated), whole.substr(0, whole.size() / 2));
  const cv::Mat image = cv::imread(dir_.File("images/" + names_[2]));
  cv::Mat smaller;
  cv::resize(image, smaller, cv::Size(image.cols / 2, image.rows / 2));
  cv::imwrite(dir_.File("images/smaller.png"), smaller);
  MatchPipelineOptions one_camera = Options(2);
  one_camera.import.database_path = dir_.File("one_camera.db");
  one_camera.import.image_names.push_back("smaller.png");
  one_camera.import.camera.single_camera = true;
  EXPECT_NE(testing::ErrorOf([&] { RunMatchPipeline(one_camera); }).find("single_camera needs one image size"),
            std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(one_camera.FeaturesPath()));
  EXPECT_FALSE(std::filesystem::exists(one_camera.import.database_path));
}

// "sub/x.png" and "sub-x.png" share hloc's pair keys: refused before the first stage file, naming both.
TEST_F(MatchPipelineRun, NamesThatShareHlocsPairKeyAreRefusedBeforeAnyStageFile) {
  std::filesystem::create_directories(dir_.File("images/sub"));
  std::filesystem::copy_file(dir_.File("images/" + names_[0]), dir_.File("images/sub/x.png"));
  std::filesystem::copy_file(dir_.File("images/" + names_[0]), dir_.File("images/sub-x.png"));
  MatchPipelineOptions o = Options(2);
  o.import.image_names = {"sub/x.png", "sub-x.png", names_[1]};
  const std::string error = testing::ErrorOf([&] { RunMatchPipeline(o); });
  EXPECT_NE(error.find("images 'sub/x.png' and 'sub-x.png' share hloc's pair key"), std::string::npos) << error;
  EXPECT_FALSE(std::filesystem::exists(o.FeaturesPath()));
}

// The stamp names the mask folder only; each image's entry records its mask's bytes, so a mask changed, added or
// removed since extraction is refused (naming the image and its mask) before the first write, not kept stale.
TEST_F(MatchPipelineRun, AChangedMaskIsRefusedInsteadOfKeepingStaleKeypoints) {
  std::filesystem::create_directories(dir_.File("masks"));
  cv::Mat mask(240, 320, CV_8UC1, cv::Scalar(255));
  mask.colRange(0, 160).setTo(0);
  const std::string mask0 = dir_.File("masks/" + names_[0] + ".png");
  cv::imwrite(mask0, mask);
  MatchPipelineOptions o = Options(3);
  o.mask_path = dir_.File("masks");
  RunMatchPipeline(o);
  const std::string database = ReadFileBytes(dir_.File("db.db"));
  EXPECT_EQ(RunMatchPipeline(o).images_extracted, 0);  // unchanged masks: a rerun is a rerun

  mask.colRange(0, 200).setTo(0);
  cv::imwrite(mask0, mask);
  std::string error = testing::ErrorOf([&] { RunMatchPipeline(o); });
  EXPECT_NE(error.find(names_[0] + ": its mask (" + mask0 + ") changed"), std::string::npos) << error;
  mask.colRange(0, 200).setTo(255);
  mask.colRange(0, 160).setTo(0);
  cv::imwrite(mask0, mask);  // the same pixels again: the same PNG bytes
  const std::string mask1 = dir_.File("masks/" + names_[1] + ".png");
  cv::imwrite(mask1, mask);  // an image that had no mask gets one
  error = testing::ErrorOf([&] { RunMatchPipeline(o); });
  EXPECT_NE(error.find(names_[1] + ": its mask (" + mask1 + ") changed"), std::string::npos) << error;
  std::filesystem::remove(mask1);
  EXPECT_EQ(RunMatchPipeline(o).images_extracted, 0);
  EXPECT_EQ(ReadFileBytes(dir_.File("db.db")), database);
}

// An image replaced by another of the same name and another size has stale keypoints in the features file: refused
// before the first write, naming the entry and both sizes.
TEST_F(MatchPipelineRun, AnEntryOfAnImageOfAnotherSizeIsRefused) {
  MatchPipelineOptions o = Options(2);
  o.import.skip_verification = true;
  o.stage = PipelineStage::kExtract;
  RunMatchPipeline(o);
  const std::string features = ReadFileBytes(o.FeaturesPath());
  const std::string image = dir_.File("images/" + names_[0]);
  cv::Mat smaller;
  cv::resize(cv::imread(image), smaller, cv::Size(160, 120), 0, 0, cv::INTER_AREA);
  cv::imwrite(image, smaller);
  o.stage = PipelineStage::kAll;
  const std::string error = testing::ErrorOf([&] { RunMatchPipeline(o); });
  EXPECT_NE(error.find(names_[0] + ": extracted from a 320x240 image, but " + image + " is 160x120"), std::string::npos)
      << error;
  EXPECT_EQ(ReadFileBytes(o.FeaturesPath()), features);
  EXPECT_FALSE(std::filesystem::exists(o.MatchesPath()));
  EXPECT_FALSE(std::filesystem::exists(dir_.File("db.db")));
}

// Images and pairs on three workers, each with its own network on one libtorch thread: every entry of the features
// file and the database are those of one worker on one thread, and every image and pair is counted once.
TEST_F(MatchPipelineRun, SeveralWorkersWriteWhatOneWorkerWrites) {
  MatchPipelineOptions one = Options(4);
  one.matcher.num_threads = 1;
  const MatchPipelineSummary alone = RunMatchPipeline(one);
  MatchPipelineOptions three = Options(4);
  three.import.database_path = dir_.File("three.db");
  three.matcher.num_threads = 3;  // a thread each
  three.workers = 3;
  const MatchPipelineSummary run = RunMatchPipeline(three);
  EXPECT_EQ(run.images_extracted, 4);
  EXPECT_EQ(run.pairs_matched, 6);
  EXPECT_EQ(run.num_matches, alone.num_matches);
  EXPECT_GT(run.seconds_encoder, 0);  // the workers' matchers' times are in the summary
  EXPECT_EQ(ReadFileBytes(dir_.File("three.db")), ReadFileBytes(dir_.File("db.db")));
  const FeaturesFile a(one.FeaturesPath(), ReadFileStamp(one.FeaturesPath()), /*writable=*/false);
  const FeaturesFile b(three.FeaturesPath(), ReadFileStamp(three.FeaturesPath()), /*writable=*/false);
  for (int i = 0; i < 4; ++i) {
    const FeatureArrays x = a.Read(names_[i]), y = b.Read(names_[i]);
    EXPECT_EQ(x.keypoints, y.keypoints) << names_[i];
    EXPECT_EQ(x.scores, y.scores) << names_[i];
    EXPECT_EQ(x.merge_descriptors, y.merge_descriptors) << names_[i];
    EXPECT_EQ(x.descriptors_16, y.descriptors_16) << names_[i];
    EXPECT_EQ(x.sift_descriptors, y.sift_descriptors) << names_[i];
  }
  // A rerun over the three workers' files finds everything in them.
  const MatchPipelineSummary again = RunMatchPipeline(three);
  EXPECT_EQ(again.images_extracted, 0);
  EXPECT_EQ(again.pairs_matched, 0);
}

// SIFT inside the pipeline: each image's rows are the network's keypoints then SIFT's, each pair's rows the network's
// matches then SIFT's own mutual-ratio matches with both indices offset by the network's counts; a rerun writes
// nothing; the stamp names SIFT; extraction in shards gives the same rows.
TEST_F(MatchPipelineRun, SiftRowsAreTheNetworksThenSiftsWithTheirIndicesOffset) {
  MatchPipelineOptions network_only = Options(3);
  network_only.matcher.sift_max_features = 0;
  const MatchPipelineSummary plain = RunMatchPipeline(network_only);
  MatchPipelineOptions o = Options(3);
  o.import.database_path = dir_.File("sift.db");
  o.matcher.sift_max_features = 500;
  const MatchPipelineSummary run = RunMatchPipeline(o);
  EXPECT_EQ(run.pairs_matched, 3);
  EXPECT_GT(run.num_matches, plain.num_matches);
  EXPECT_NE(ReadFileStamp(o.FeaturesPath()).options.find("sift_max_features=500\n"), std::string::npos);
  EXPECT_NE(ReadFileStamp(o.MatchesPath()).options.find("sift_max_ratio=0.8\n"), std::string::npos);

  const Database without = Database::Open(dir_.File("db.db"), Database::Mode::kReadOnly);
  const Database with = Database::Open(dir_.File("sift.db"), Database::Mode::kReadOnly);
  const FeaturesFile features(o.FeaturesPath(), ReadFileStamp(o.FeaturesPath()), /*writable=*/false);
  std::vector<FeatureArrays> arrays;
  std::vector<image_t> ids_with, ids_without;
  for (int i = 0; i < 3; ++i) {
    arrays.push_back(features.Read(names_[i]));
    ids_with.push_back(with.ReadImageWithName(names_[i])->image_id);
    ids_without.push_back(without.ReadImageWithName(names_[i])->image_id);
    const Keypoints k_with = with.ReadKeypoints(ids_with[i]), k_without = without.ReadKeypoints(ids_without[i]);
    const int n = arrays[i].num_network_keypoints();
    ASSERT_EQ(k_without.rows(), n);
    ASSERT_GT(k_with.rows(), n + 50) << "few SIFT keypoints in " << names_[i];
    ASSERT_EQ(static_cast<size_t>(k_with.rows() - n), arrays[i].sift_descriptors.size() / kSiftDimension);
    for (int r = 0; r < n; ++r) {
      ASSERT_EQ(k_with.data[r * k_with.cols], k_without.data[r * k_without.cols]) << names_[i] << " row " << r;
      ASSERT_EQ(k_with.data[r * k_with.cols + 1], k_without.data[r * k_without.cols + 1]) << names_[i] << " row " << r;
    }
  }
  for (const auto& [a, b] : std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {1, 2}}) {
    const FeatureMatches m_with = with.ReadMatches(ids_with[a], ids_with[b]);
    const FeatureMatches m_without = without.ReadMatches(ids_without[a], ids_without[b]);
    const auto na = static_cast<uint32_t>(arrays[a].num_network_keypoints());
    const auto nb = static_cast<uint32_t>(arrays[b].num_network_keypoints());
    FeatureMatches network, sift;
    for (const FeatureMatch& m : m_with) (m.idx1 < na ? network : sift).push_back(m);
    EXPECT_EQ(network, m_without) << a << "-" << b;
    FeatureMatches expected;
    for (const auto& [i, j] :
         MatchSiftDescriptors(arrays[a].sift_descriptors, arrays[b].sift_descriptors, 0.8f, nullptr)) {
      expected.push_back({i + na, j + nb});
    }
    std::sort(expected.begin(), expected.end(), [](auto& x, auto& y) { return x.idx1 < y.idx1; });
    std::sort(sift.begin(), sift.end(), [](auto& x, auto& y) { return x.idx1 < y.idx1; });
    EXPECT_EQ(sift, expected) << a << "-" << b;
    EXPECT_GT(sift.size(), 10u) << a << "-" << b;
  }

  // A rerun writes nothing; a run without SIFT over SIFT's files is refused naming the option.
  const std::string database = ReadFileBytes(dir_.File("sift.db")), file = ReadFileBytes(o.FeaturesPath());
  const MatchPipelineSummary again = RunMatchPipeline(o);
  EXPECT_EQ(again.images_extracted + again.pairs_matched + again.import->keypoints_written, 0);
  EXPECT_EQ(ReadFileBytes(dir_.File("sift.db")), database);
  EXPECT_EQ(ReadFileBytes(o.FeaturesPath()), file);
  MatchPipelineOptions no_sift = o;
  no_sift.matcher.sift_max_features = 0;
  const std::string error = testing::ErrorOf([&] { RunMatchPipeline(no_sift); });
  EXPECT_NE(error.find("sift_max_features=500"), std::string::npos) << error;

  // Extraction in two shards, then the rest: the same keypoint and match rows.
  MatchPipelineOptions sharded = o;
  sharded.import.database_path = dir_.File("sharded.db");
  sharded.stage = PipelineStage::kExtract;
  for (const char* shard : {"1/2", "2/2"}) {
    sharded.shard = shard;
    RunMatchPipeline(sharded);
  }
  sharded.shard = "";
  sharded.stage = PipelineStage::kAll;
  const MatchPipelineSummary rest = RunMatchPipeline(sharded);
  EXPECT_EQ(rest.images_extracted, 0);
  const Database from_shards = Database::Open(dir_.File("sharded.db"), Database::Mode::kReadOnly);
  for (int i = 0; i < 3; ++i) {
    const image_t id = from_shards.ReadImageWithName(names_[i])->image_id;
    EXPECT_EQ(from_shards.ReadKeypoints(id).data, with.ReadKeypoints(ids_with[i]).data) << names_[i];
  }
  EXPECT_EQ(from_shards.NumRows("matches"), 3);
}

}  // namespace
}  // namespace superncn
