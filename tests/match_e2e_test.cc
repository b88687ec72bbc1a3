// End to end: superncn_colmap_match on real photos with the real colmap (verification), rerun, SIGKILL and bad input.
// Untrained weights (--allow_untrained) keep these tests independent of the shipped model; its quality is tested in
// tests/trained_model_test.cc.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "colmap_plugin/database.h"
#include "colmap_plugin/subprocess.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

using testing::CountRows;

std::string MatchBinary() { return testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match"; }

// Four photos of Sacre-Coeur, sequential pairs: 3 pairs at 640 px.
class MatchCommand : public ::testing::Test {
 protected:
  std::vector<std::string> Args(const std::string& db) {
    return {MatchBinary(), "--database_path", db, "--image_path", images_, "--image_list_path", list_,
            "--pairing", "sequential", "--sequential_overlap", "1", "--max_image_size", "640", "--allow_untrained",
            "--weights", ""};
  }
  void SetUp() override {
    const std::string images = testing::SharedDataPath("sfm/hloc_sacre_coeur/images");
    if (images.empty()) {
      if (testing::RunningInCI()) FAIL() << "CI=true but ../shared/data/sfm/hloc_sacre_coeur/images is missing";
      GTEST_SKIP() << "../shared/data/sfm/hloc_sacre_coeur/images is absent: skipping";
    }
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
  EXPECT_NE(again.output.find("0 matched, 3 already in the database"), std::string::npos) << again.output;
  EXPECT_NE(again.output.find("0 encoded"), std::string::npos) << again.output;
  EXPECT_EQ(CountRows(db, "matches"), 3);
  EXPECT_EQ(CountRows(db, "keypoints"), 4);
}

TEST_F(MatchCommand, ASigkilledRunLeavesADatabaseColmapOpensAndARerunCompletes) {
  const std::string db = dir_.File("db.db");
  auto args = Args(db);
  args.insert(args.end(), {"--pair_batch_size", "1", "--skip_verification"});
  const int pid = testing::Spawn(args);
  const int at_kill = testing::KillWhenRowsReach(pid, db, "matches", 1);
  ASSERT_GE(at_kill, 1) << "the run finished before it could be killed";
  EXPECT_LT(at_kill, 3);
  EXPECT_EQ(CountRows(db, "matches"), at_kill);
  EXPECT_EQ(CountRows(db, "keypoints"), 4);
  args.pop_back();  // verification on the rerun
  const ProcessResult rerun = RunProcess(args);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.Tail(20);
  EXPECT_EQ(CountRows(db, "matches"), 3);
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

  auto unwritable = Args(dir_.File("no_such_dir/db.db"));
  const ProcessResult r = RunProcess(unwritable);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("no_such_dir/db.db"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace superncn
