// End to end: superncn_colmap_match on real photos with the real colmap (verification), rerun, SIGKILL and bad input.
// Untrained weights (--allow_untrained) keep these tests independent of the shipped model; its quality is tested in
// tests/trained_model_test.cc.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>
#include <sstream>

#include "colmap_db/database.h"
#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

using testing::CountRows;

std::string MatchBinary() { return testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match"; }

// Four photos of Sacre-Coeur, sequential pairs: 3 pairs at 640 px.
class MatchCommand : public ::testing::Test {
 protected:
  std::vector<std::string> Args(const std::string& db) {
    return {MatchBinary(), "--database_path",      db,          "--image_path",
            images_,       "--image_list_path",    list_,       "--pairing",
            "sequential",  "--sequential_overlap", "1",         "--max_image_size",
            "640",         "--allow_untrained",    "--weights", ""};
  }
  void SetUp() override {
    SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
    images_ = images;
    list_ = dir_.File("list.txt");
    std::ofstream(list_) << "02928139_3448003521.jpg\n03903474_1471484089.jpg\n10265353_3838484249.jpg\n"
                            "17295357_9106075285.jpg\n";
  }
  testing::TempDir dir_;
  std::string images_, list_;
};

TEST_F(MatchCommand, WritesKeypointsAndMatchesThatColmapVerifiesAndARerunIsANoOp) {
  const std::string db = dir_.File("db.db");
  auto args = Args(db);
  const ProcessResult r = RunProcess(args);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(20);
  EXPECT_NE(r.output.find("3 matched"), std::string::npos) << r.output;
  EXPECT_EQ(CountRows(db, "images"), 4);
  EXPECT_EQ(CountRows(db, "keypoints"), 4);
  EXPECT_EQ(CountRows(db, "matches"), 3);
  EXPECT_EQ(CountRows(db, "two_view_geometries"), 3);  // COLMAP read and verified every pair
  {
    const Database database = Database::Open(db, Database::Mode::kReadOnly);
    const auto img = database.ReadImageWithName("02928139_3448003521.jpg");
    ASSERT_TRUE(img);
    const Keypoints kp = database.ReadKeypoints(img->image_id);
    const auto camera = database.ReadCamera(img->camera_id);
    EXPECT_GT(kp.rows(), 500);
    for (int i = 0; i < kp.rows(); ++i) {
      ASSERT_GE(kp.data[2 * i], 0);
      ASSERT_LE(kp.data[2 * i], camera->width);
      ASSERT_LE(kp.data[2 * i + 1], camera->height);
    }
  }
  const ProcessResult again = RunProcess(args);
  ASSERT_EQ(again.exit_code, 0) << again.Tail(20);
  EXPECT_NE(again.output.find("0 extracted, 4 already in"), std::string::npos) << again.output;
  EXPECT_NE(again.output.find("0 matched, 3 already in"), std::string::npos) << again.output;
  EXPECT_NE(again.output.find("pairs written:        0 (3 already had matches, kept)"), std::string::npos)
      << again.output;
  EXPECT_EQ(CountRows(db, "matches"), 3);
  EXPECT_EQ(CountRows(db, "keypoints"), 4);
}

// A kill in the match stage, inside a pair's write after at least one pair is committed (the database's own batches
// under a kill are tested where the one writer is, tests/import_e2e_test.cc ImportKill): the rerun keeps the
// extracted images and the committed pairs and completes.
TEST_F(MatchCommand, ASigkilledMatchStageLeavesFilesTheRerunCompletes) {
  const std::string db = dir_.File("db.db");
  const int pid = testing::Spawn(Args(db));
  ASSERT_TRUE(testing::KillInsideAWriteAfterACommit(pid, dir_.File("db.matches.h5"), 1 << 10))
      << "the run ended before its first pair";
  EXPECT_FALSE(std::filesystem::exists(db)) << "the database is written only by the import stage";
  const ProcessResult rerun = RunProcess(Args(db));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.Tail(20);
  EXPECT_NE(rerun.output.find("0 extracted, 4 already in"), std::string::npos) << rerun.output;
  EXPECT_EQ(rerun.output.find("3 matched, 0 already in"), std::string::npos) << "no pair was kept: " << rerun.output;
  EXPECT_EQ(CountRows(db, "matches"), 3);
  EXPECT_EQ(CountRows(db, "two_view_geometries"), 3);
}

// Every image's keypoints and every pair's matches, by names.
std::map<std::string, std::vector<float>> KeypointsByName(const std::string& db_path) {
  const Database db = Database::Open(db_path, Database::Mode::kReadOnly);
  std::map<std::string, std::vector<float>> out;
  for (const auto& image : db.ReadAllImages()) out[image.name] = db.ReadKeypoints(image.image_id).data;
  return out;
}
// The images' maps the refine stage computed, from its summary ("(of which K images' maps"); -1 when absent.
int RefinementMapsIn(const std::string& output) {
  const std::string before = "(of which ";
  const size_t at = output.find(before);
  return at == std::string::npos ? -1 : std::atoi(output.c_str() + at + before.size());
}

std::map<std::pair<std::string, std::string>, FeatureMatches> MatchesByNames(const std::string& db_path) {
  const Database db = Database::Open(db_path, Database::Mode::kReadOnly);
  const auto images = db.ReadAllImages();
  std::map<std::pair<std::string, std::string>, FeatureMatches> out;
  for (const auto& a : images) {
    for (const auto& b : images) {
      if (a.name < b.name && db.ExistsMatches(a.image_id, b.image_id)) {
        out[{a.name, b.name}] = db.ReadMatches(a.image_id, b.image_id);
      }
    }
  }
  return out;
}

TEST_F(MatchCommand, StagesRunOneByOneGiveTheDatabaseOfOneRun) {
  const std::string one_run = dir_.File("one.db");
  ASSERT_EQ(RunProcess(Args(one_run)).exit_code, 0);
  const std::string staged = dir_.File("staged.db");
  for (const std::string stage : {"extract", "match", "refine", "import"}) {
    auto args = Args(staged);
    args.insert(args.end(), {"--stage", stage});
    const ProcessResult r = RunProcess(args);
    ASSERT_EQ(r.exit_code, 0) << stage << ": " << r.Tail(20);
    EXPECT_EQ(std::filesystem::exists(staged), stage == "import") << stage << " must not touch the database";
  }
  EXPECT_TRUE(std::filesystem::exists(dir_.File("staged.features.h5")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("staged.matches.h5")));
  EXPECT_TRUE(std::filesystem::exists(dir_.File("staged.refined.h5")));
  EXPECT_EQ(KeypointsByName(staged), KeypointsByName(one_run));
  const auto matches = MatchesByNames(staged);
  EXPECT_EQ(matches.size(), 3u);
  EXPECT_EQ(matches, MatchesByNames(one_run));
  EXPECT_EQ(CountRows(staged, "two_view_geometries"), 3);

  // The match stage before extraction has nothing to read, and says which stage to run.
  auto early = Args(dir_.File("early.db"));
  early.insert(early.end(), {"--stage", "match"});
  const ProcessResult r = RunProcess(early);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("early.features.h5: no features for image '02928139_3448003521.jpg' in it or its shard "
                          "files (run --stage extract first)"),
            std::string::npos)
      << r.output;
}

// --refine_keypoints (the default): the refine stage moves tracked keypoints, each by at most the bound, and keeps
// the matches; the stages run one by one give the one run's database; a rerun with more pairs keeps the refined
// keypoints.
TEST_F(MatchCommand, RefinementMovesTrackedKeypointsWithinTheBound) {
  std::ofstream(list_) << "02928139_3448003521.jpg\n03903474_1471484089.jpg\n10265353_3838484249.jpg\n";
  const std::string plain = dir_.File("plain.db"), refined = dir_.File("refined.db");
  auto plain_args = Args(plain);
  // The network's keypoints alone: SIFT's are not refined (feature_adjustment_test checks that they stay).
  plain_args.insert(plain_args.end(), {"--skip_verification", "--refine_keypoints", "0", "--sift_max_features", "0"});
  ASSERT_EQ(RunProcess(plain_args).exit_code, 0);
  auto refined_args = Args(refined);
  refined_args.insert(refined_args.end(),
                      {"--skip_verification", "--refine_keypoints", "1", "--sift_max_features", "0"});
  const ProcessResult r = RunProcess(refined_args);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(20);
  EXPECT_NE(r.output.find("refinement:"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(dir_.File("refined.refined.h5")));
  EXPECT_EQ(MatchesByNames(refined), MatchesByNames(plain));
  const Database a = Database::Open(plain, Database::Mode::kReadOnly);
  const Database b = Database::Open(refined, Database::Mode::kReadOnly);
  int moved = 0, total = 0;
  for (const auto& image : a.ReadAllImages()) {
    const Keypoints before = a.ReadKeypoints(image.image_id);
    const Keypoints after = b.ReadKeypoints(b.ReadImageWithName(image.name)->image_id);
    ASSERT_EQ(after.rows(), before.rows()) << image.name;
    const cv::Mat photo = cv::imread(images_ + "/" + image.name, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
    // 2 network pixels (the default bound) at 640 px on the long side, in image pixels.
    const double bound = 2.0 * std::max(photo.cols, photo.rows) / 640.0 + 0.05;
    for (int k = 0; k < before.rows(); ++k) {
      const double dx = after.data[k * after.cols] - before.data[k * before.cols];
      const double dy = after.data[k * after.cols + 1] - before.data[k * before.cols + 1];
      ASSERT_LE(std::abs(dx), bound) << image.name << " keypoint " << k;
      ASSERT_LE(std::abs(dy), bound) << image.name << " keypoint " << k;
      moved += dx != 0 || dy != 0;
      ++total;
    }
  }
  // Each track keeps one observation as its reference and moves the others: at least one keypoint per match moves,
  // but for the few that the features already agree on.
  size_t matched = 0;
  for (const auto& [pair, matches] : MatchesByNames(plain)) matched += matches.size();
  EXPECT_GT(moved, static_cast<int>(matched / 2)) << "of " << total << " keypoints, " << matched << " matches";

  // Staged; staged without the stored windows (--refinement_patches 0); staged from features extracted without
  // refinement (as files from before 2026-12-24). The extract stage stores the windows around each keypoint, so the
  // refine stage runs no encoder; without them it samples the references' features, so the refine stage computes
  // the maps of the refined images alone; without either, of every image in a track. The same keypoints each way.
  std::map<std::string, int> refine_maps;
  for (const std::string run : {"staged", "no_patches", "unsampled"}) {
    const std::string db = dir_.File(run + ".db");
    for (const std::string stage : {"extract", "match", "refine", "import"}) {
      auto args = Args(db);
      const std::string refine = run == "unsampled" && stage == "extract" ? "0" : "1";
      args.insert(args.end(),
                  {"--skip_verification", "--refine_keypoints", refine, "--sift_max_features", "0", "--stage", stage});
      if (run == "no_patches") args.insert(args.end(), {"--refinement_patches", "0"});
      const ProcessResult s = RunProcess(args);
      ASSERT_EQ(s.exit_code, 0) << stage << ": " << s.Tail(20);
      if (stage == "refine") refine_maps[run] = RefinementMapsIn(s.output);
    }
    EXPECT_EQ(KeypointsByName(db), KeypointsByName(refined)) << run;
  }
  EXPECT_EQ(refine_maps["staged"], 0);
  EXPECT_GT(refine_maps["no_patches"], 0);
  EXPECT_LT(refine_maps["no_patches"], refine_maps["unsampled"]);

  // More pairs later: the images already refined keep their keypoints (the database holds them) and anchor the
  // tracks; the new pair's matches are added.
  const auto keypoints_before = KeypointsByName(refined);
  auto more_pairs = Args(refined);
  more_pairs.insert(more_pairs.end(), {"--skip_verification", "--sift_max_features", "0", "--sequential_overlap", "2"});
  more_pairs.erase(std::find(more_pairs.begin(), more_pairs.end(), "--sequential_overlap"),
                   std::find(more_pairs.begin(), more_pairs.end(), "--sequential_overlap") + 2);
  const ProcessResult more = RunProcess(more_pairs);
  ASSERT_EQ(more.exit_code, 0) << more.Tail(20);
  EXPECT_EQ(KeypointsByName(refined), keypoints_before);
  EXPECT_EQ(MatchesByNames(refined).size(), 3u);
}

// An image added to a refined database later is refined against the earlier images' refined keypoints without
// their maps: the refined file keeps the features at the keypoints the refinement moved. The same keypoints as a
// run over features extracted without refinement (each earlier image then gives its references from its map).
TEST_F(MatchCommand, AnImageAddedLaterIsRefinedWithoutTheEarlierImagesMaps) {
  const std::vector<std::string> first = {"02928139_3448003521.jpg", "03903474_1471484089.jpg",
                                          "10265353_3838484249.jpg"};
  std::map<std::string, int> maps_of_second_run;
  std::map<std::string, std::map<std::string, std::vector<float>>> keypoints;
  for (const std::string run : {"sampled", "unsampled"}) {
    const std::string db = dir_.File(run + ".db");
    for (const int images : {3, 4}) {
      std::ofstream list(list_);
      for (const auto& name : first) list << name << "\n";
      if (images == 4) list << "17295357_9106075285.jpg\n";
      list.close();
      // Without samples: the extract stage with refinement off first, then the run over its features.
      const std::vector<std::string> stages =
          run == "unsampled" ? std::vector<std::string>{"extract", "all"} : std::vector<std::string>{"all"};
      for (const std::string& stage : stages) {
        auto args = Args(db);
        const std::string refine = stage == "extract" ? "0" : "1";
        args.insert(args.end(), {"--skip_verification", "--refine_keypoints", refine, "--sift_max_features", "0",
                                 "--stage", stage});
        const ProcessResult r = RunProcess(args);
        ASSERT_EQ(r.exit_code, 0) << run << " " << images << " " << stage << ": " << r.Tail(20);
        if (stage == "all" && images == 4) maps_of_second_run[run] = RefinementMapsIn(r.output);
      }
    }
    keypoints[run] = KeypointsByName(db);
  }
  EXPECT_EQ(keypoints["sampled"], keypoints["unsampled"]);
  // No map: the new image's windows were stored at its extraction; the run without samples maps the new image and
  // the earlier image it is matched with.
  EXPECT_EQ(maps_of_second_run["sampled"], 0);
  EXPECT_EQ(maps_of_second_run["unsampled"], 2);
}

// Two shards of each stage (as two Slurm array tasks would run them) and one import give one run's database. Shard
// 1/2 runs while shard 2/2's file is locked, as HDF5 locks a file its writer has open: a shard never opens the
// files of the shards beside it.
TEST_F(MatchCommand, ShardedStagesGiveTheDatabaseOfOneRun) {
  const std::string one_run = dir_.File("one.db");
  ASSERT_EQ(RunProcess(Args(one_run)).exit_code, 0);
  const std::string sharded = dir_.File("sharded.db");
  for (const std::string stage : {"extract", "match", "refine"}) {
    for (const std::string shard : {"2/2", "1/2"}) {
      auto args = Args(sharded);
      args.insert(args.end(), {"--stage", stage, "--shard", shard});
      const std::string file = stage == "extract" ? "features" : stage == "match" ? "matches" : "refined";
      const std::string beside = dir_.File("sharded." + file + ".shard-2-of-2.h5");
      const int fd = shard == "1/2" ? open(beside.c_str(), O_RDONLY) : -1;
      if (shard == "1/2") {
        ASSERT_TRUE(fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) == 0) << beside;
      }
      const ProcessResult r = RunProcess(args);
      if (fd >= 0) close(fd);
      ASSERT_EQ(r.exit_code, 0) << stage << " " << shard << ": " << r.Tail(20);
    }
  }
  for (const std::string file : {"features", "matches", "refined"}) {
    for (const std::string shard : {"1-of-2", "2-of-2"}) {
      EXPECT_TRUE(std::filesystem::exists(dir_.File("sharded." + file + ".shard-" + shard + ".h5"))) << file << shard;
    }
  }
  EXPECT_FALSE(std::filesystem::exists(dir_.File("sharded.refined.h5")));
  // The one import reads every shard file; the refined keypoints are the one run's (tracks and references come
  // from every pair in each shard).
  auto import = Args(sharded);
  import.insert(import.end(), {"--stage", "import"});
  const ProcessResult imported = RunProcess(import);
  ASSERT_EQ(imported.exit_code, 0) << imported.Tail(20);
  EXPECT_EQ(KeypointsByName(sharded), KeypointsByName(one_run));
  EXPECT_EQ(MatchesByNames(sharded), MatchesByNames(one_run));
  EXPECT_EQ(CountRows(sharded, "two_view_geometries"), 3);
  // A shard of the import would write the database from several processes: refused.
  auto sharded_import = Args(sharded);
  sharded_import.insert(sharded_import.end(), {"--stage", "import", "--shard", "1/2"});
  const ProcessResult refused = RunProcess(sharded_import);
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("--shard needs --stage extract, match or refine"), std::string::npos) << refused.output;
}

// A kill while the features file is being written (inside an image's write after at least one is committed): the
// next run opens the file, drops the unfinished entry and completes. Extracted on two workers: their one writer
// commits entry by entry as one worker's does.
TEST_F(MatchCommand, ASigkilledExtractionLeavesAFeaturesFileTheRerunCompletes) {
  const std::string db = dir_.File("db.db"), features = dir_.File("db.features.h5");
  auto args = Args(db);
  args.insert(args.end(), {"--workers", "2"});
  const int pid = testing::Spawn(args);
  ASSERT_TRUE(testing::KillInsideAWriteAfterACommit(pid, features, 1 << 20)) << "the run ended before its first image";
  EXPECT_FALSE(std::filesystem::exists(db)) << "the database is written only by the import stage";
  const ProcessResult rerun = RunProcess(Args(db));
  ASSERT_EQ(rerun.exit_code, 0) << rerun.Tail(20);
  EXPECT_EQ(rerun.output.find("0 already in " + features), std::string::npos) << "nothing was kept: " << rerun.output;
  EXPECT_EQ(CountRows(db, "keypoints"), 4);
  EXPECT_EQ(CountRows(db, "two_view_geometries"), 3);
}

TEST_F(MatchCommand, BadInputGetsOneClearErrorAndLeavesTheDatabaseUntouched) {
  const std::string db = dir_.File("db.db");
  ASSERT_EQ(RunProcess(Args(db)).exit_code, 0);
  const std::string before = testing::ReadFileBytes(db);
  auto expect_error = [&](std::vector<std::string> args, const std::string& message) {
    const ProcessResult r = RunProcess(args);
    EXPECT_NE(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_EQ(testing::ReadFileBytes(db), before) << message;
  };
  std::ofstream(dir_.File("pairs.txt")) << "02928139_3448003521.jpg nope.jpg\n";
  auto pairs = Args(db);
  pairs.insert(pairs.end(), {"--pairs_path", dir_.File("pairs.txt")});
  expect_error(pairs, "pairs.txt:1: unknown image 'nope.jpg'");

  auto threads = Args(db);
  threads.insert(threads.end(), {"--colmap_threads", "0"});
  expect_error(threads, "--colmap_threads must be -1 or >= 1");

  std::ofstream(dir_.File("bad.pt")) << "not a checkpoint";
  auto weights = Args(db);
  weights.back() = dir_.File("bad.pt");
  expect_error(weights, "bad.pt: not a SuperNCN checkpoint");

  std::filesystem::create_directories(dir_.File("images"));
  std::filesystem::copy_file(images_ + "/02928139_3448003521.jpg", dir_.File("images/a.jpg"));
  std::ofstream(dir_.File("images/broken.jpg")) << "truncated";
  expect_error({MatchBinary(), "--database_path", db, "--image_path", dir_.File("images"), "--max_image_size", "640",
                "--allow_untrained", "--weights", ""},
               "broken.jpg: cannot decode image");

  // Features of other options are not mixed with this run's.
  auto other_size = Args(db);
  other_size[std::find(other_size.begin(), other_size.end(), "640") - other_size.begin()] = "480";
  expect_error(other_size,
               "db.features.h5: made with other options (this run has 'max_image_size=480', the file "
               "'max_image_size=640')");

  auto unwritable = Args(dir_.File("no_such_dir/db.db"));
  const ProcessResult r = RunProcess(unwritable);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no_such_dir/db.db"), std::string::npos) << r.output;
}

// --mask_path as COLMAP's ImageReader: <mask_path>/<name>.png, no keypoints where it is 0; an image without a mask
// file keeps all of its keypoints; a mask of the wrong size is refused before the first write.
TEST_F(MatchCommand, MasksRemoveKeypointsWhereTheyAreZero) {
  const std::string masked = "02928139_3448003521.jpg", unmasked = "03903474_1471484089.jpg";
  std::ofstream(list_) << masked << "\n" << unmasked << "\n";
  const cv::Mat image = cv::imread(images_ + "/" + masked, cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION);
  ASSERT_FALSE(image.empty());
  cv::Mat mask(image.size(), CV_8UC1, cv::Scalar(255));
  mask.colRange(0, image.cols / 2).setTo(0);
  std::filesystem::create_directories(dir_.File("masks"));
  ASSERT_TRUE(cv::imwrite(dir_.File("masks/" + masked + ".png"), mask));
  const std::string db = dir_.File("db.db");
  auto args = Args(db);
  args.insert(args.end(), {"--mask_path", dir_.File("masks"), "--skip_verification"});
  const ProcessResult r = RunProcess(args);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(20);
  {
    const Database database = Database::Open(db, Database::Mode::kReadOnly);
    const Keypoints left_out = database.ReadKeypoints(database.ReadImageWithName(masked)->image_id);
    ASSERT_GT(left_out.rows(), 100);
    for (int i = 0; i < left_out.rows(); ++i) ASSERT_GE(left_out.data[2 * i], image.cols / 2) << i;
    const Keypoints whole = database.ReadKeypoints(database.ReadImageWithName(unmasked)->image_id);
    int left = 0;
    for (int i = 0; i < whole.rows(); ++i) left += whole.data[2 * i] < image.cols / 2;
    EXPECT_GT(left, 100);  // the unmasked photo has keypoints on its left half too
  }
  const std::string before = testing::ReadFileBytes(db);
  std::filesystem::create_directories(dir_.File("bad_masks"));
  ASSERT_TRUE(cv::imwrite(dir_.File("bad_masks/" + masked + ".png"), mask.rowRange(0, 10)));
  auto bad = Args(db);
  bad.insert(bad.end(), {"--mask_path", dir_.File("bad_masks"), "--skip_verification"});
  const ProcessResult refused = RunProcess(bad);
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(
      refused.output.find("bad_masks/" + masked + ".png: mask is " + std::to_string(image.cols) + "x10, its image"),
      std::string::npos)
      << refused.output;
  EXPECT_EQ(testing::ReadFileBytes(db), before);
}

// Each command's --help reads as COLMAP's: every flag has a description, choices print as {a, b, c}.
TEST(Help, EveryFlagOfEveryCommandHasADescriptionAndChoicesAreNames) {
  for (const std::string binary : {MatchBinary(), testing::BinaryDir() + "/importer/superncn_import",
                                   testing::BinaryDir() + "/colmap_plugin/superncn_show_matches"}) {
    const ProcessResult help = RunProcess({binary, "--help"});
    ASSERT_EQ(help.exit_code, 0) << help.output;
    EXPECT_EQ(help.output.find("ENUM"), std::string::npos) << binary << ":\n" << help.output;
    EXPECT_EQ(help.output.find("->0"), std::string::npos) << binary << ":\n" << help.output;
    std::vector<std::string> lines;
    std::istringstream in(help.output);
    for (std::string line; std::getline(in, line);) lines.push_back(line);
    const std::regex option(R"(^  (-[a-z],)?--[a-z][a-z0-9_]*)");
    const std::regex next_line(R"(^ {10,}\S)");  // a description on the line below the flag
    // CLI11 starts a description in column 30, on the flag's line when the flag fits before it.
    const auto same_line = [](const std::string& l) { return l.size() > 30 && l[29] == ' ' && l[30] != ' '; };
    int options = 0;
    for (size_t i = 0; i < lines.size(); ++i) {
      if (!std::regex_search(lines[i], option)) continue;
      ++options;
      const bool described =
          same_line(lines[i]) || (i + 1 < lines.size() && std::regex_search(lines[i + 1], next_line) &&
                                  !std::regex_search(lines[i + 1], option));
      EXPECT_TRUE(described) << binary << ": no description for '" << lines[i] << "'";
    }
    EXPECT_GE(options, 5) << binary;
  }
  const ProcessResult help = RunProcess({MatchBinary(), "--help"});
  EXPECT_NE(help.output.find("--pairing {exhaustive, sequential, retrieval}=exhaustive"), std::string::npos)
      << help.output;
  EXPECT_NE(help.output.find("extract (the features file) -> match (the matches file) -> refine"), std::string::npos)
      << help.output;
}

// Every flag the README shows for the commands is one that the command knows (its --help).
TEST(Readme, ShowsOnlyFlagsTheCommandsKnow) {
  std::ifstream in(testing::SourceDir() + "/README.md");
  const std::string readme((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(readme.empty());
  const std::vector<std::pair<std::string, std::string>> sections = {
      {"## Matching a collection with SuperNCN", MatchBinary()},
      {"## Importing features of another tool", testing::BinaryDir() + "/importer/superncn_import"},
      {"## Localising new images", MatchBinary()},
      {"## Looking at matches", testing::BinaryDir() + "/colmap_plugin/superncn_show_matches"}};
  for (const auto& [heading, binary] : sections) {
    const size_t start = readme.find(heading);
    ASSERT_NE(start, std::string::npos) << heading;
    const size_t end = readme.find("\n## ", start + heading.size());
    const std::string section = readme.substr(start, end - start);
    const ProcessResult help = RunProcess({binary, "--help"});
    ASSERT_EQ(help.exit_code, 0) << help.output;
    const std::regex flag(R"(--[a-z][a-z0-9_]+)");
    int checked = 0;
    for (auto it = std::sregex_iterator(section.begin(), section.end(), flag); it != std::sregex_iterator(); ++it) {
      const std::string name = it->str();
      const std::regex in_help(name + "(?![a-z0-9_])");
      EXPECT_TRUE(std::regex_search(help.output, in_help)) << heading << ": " << name << " is not a flag of " << binary;
      ++checked;
    }
    EXPECT_GE(checked, 4) << heading;
  }
}

}  // namespace
}  // namespace superncn
