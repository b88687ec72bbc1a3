// End to end: OpenCV SIFT as an external tool -> each import format -> superncn_import (real colmap verification)
// -> colmap mapper on the real hloc_sacre_coeur photos. And a SIGKILL in the middle of an import.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "bench/opencv_export.h"
#include "colmap_db/colmap_runner.h"
#include "colmap_db/database.h"
#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

std::string ImportBinary() { return testing::BinaryDir() + "/importer/superncn_import"; }

std::vector<std::string> ImportArgs(const std::string& format, const std::string& db, const std::string& images,
                                    const std::string& features_dir) {
  std::vector<std::string> args = {ImportBinary(), "--database_path", db, "--image_path", images, "--format", format};
  if (format == "colmap_text") {
    args.insert(args.end(),
                {"--keypoints_dir", features_dir + "/keypoints", "--matches_path", features_dir + "/matches.txt"});
  } else {
    args.insert(args.end(),
                {"--features_path", features_dir + "/features.h5", "--matches_path", features_dir + "/matches.h5"});
  }
  return args;
}

class ImportEndToEnd : public ::testing::TestWithParam<std::string> {};

TEST_P(ImportEndToEnd, ReconstructsSacreCoeurFromImportedSiftMatches) {
  SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
  testing::TempDir dir;
  OpenCVExportOptions o;
  o.image_path = images;
  o.output_dir = dir.File("features");
  o.format = ParseImportFormat(GetParam());
  // COLMAP's own SIFT keeps ~9000 keypoints here with ratio 0.8; the paper's 1000 / 0.75 are too few for mapping.
  o.features.max_keypoints = 8000;
  o.features.ratio = 0.8;
  const auto exported = RunOpenCVExport(o);
  ASSERT_EQ(exported.num_images, 10);
  ASSERT_EQ(exported.num_pairs, 45);

  const std::string db = dir.File("db.db");
  const ProcessResult imported = RunProcess(ImportArgs(GetParam(), db, images, o.output_dir));
  ASSERT_EQ(imported.exit_code, 0) << imported.output;
  EXPECT_NE(imported.output.find("pairs written:        45"), std::string::npos) << imported.output;
  {
    Database database = Database::Open(db, Database::Mode::kReadOnly);
    EXPECT_EQ(database.NumRows("images"), 10);
    EXPECT_EQ(database.NumRows("keypoints"), 10);
    EXPECT_EQ(database.NumRows("two_view_geometries"), 45);
  }
  const ColmapRunner colmap;
  const ReconstructionSummary s = colmap.Map(db, images, dir.File("sparse"), MapperOptions{});
  std::cerr << GetParam() << ": " << s.ToString();
  EXPECT_GE(s.num_registered_images, 8);
  EXPECT_LT(s.mean_reprojection_error, 2.0);
  EXPECT_GT(s.num_points, 500);
}

INSTANTIATE_TEST_SUITE_P(Formats, ImportEndToEnd, ::testing::Values("colmap_text", "hloc_h5"));

using testing::CountRows;

TEST(ImportKill, ASigkilledImportLeavesWholeBatchesThatColmapOpensAndARerunCompletes) {
  SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
  testing::TempDir dir;
  OpenCVExportOptions o;
  o.image_path = images;
  o.output_dir = dir.File("features");
  o.features.max_keypoints = 2000;
  RunOpenCVExport(o);
  const std::string db = dir.File("db.db");
  auto args = ImportArgs("colmap_text", db, images, o.output_dir);
  args.insert(args.end(), {"--image_batch_size", "1", "--pair_batch_size", "1", "--skip_verification"});

  // Niced, so that on a loaded machine the poller is scheduled before the import's next commit, not after it.
  const pid_t pid = testing::Spawn(args, /*niceness=*/10);
  const int pairs_at_kill = testing::KillWhenRowsReach(pid, db, "matches", 1);
  ASSERT_GE(pairs_at_kill, 0) << "the import finished before it could be killed";
  std::cerr << "killed with " << pairs_at_kill << " of 45 pairs committed\n";
  EXPECT_EQ(CountRows(db, "matches"), pairs_at_kill);  // the open batch was rolled back, the committed ones stay
  EXPECT_GE(pairs_at_kill, 1);
  EXPECT_LT(pairs_at_kill, 45);
  EXPECT_EQ(CountRows(db, "keypoints"), 10);  // images come before pairs, each batch whole

  // The real colmap opens the interrupted database and verifies what is there.
  {
    Database database = Database::Open(db, Database::Mode::kReadOnly);
    std::vector<std::pair<std::string, std::string>> names;
    for (const auto& [a, b] : database.ReadMatchedPairs()) {
      names.emplace_back(database.ReadAllImages()[a - 1].name, database.ReadAllImages()[b - 1].name);
    }
    WritePairsFile(dir.File("pairs.txt"), names);
  }
  ColmapRunner().VerifyMatches(db, dir.File("pairs.txt"), VerificationOptions{});
  EXPECT_EQ(CountRows(db, "two_view_geometries"), pairs_at_kill);

  // A rerun finishes the rest and verifies it.
  args.pop_back();
  const ProcessResult rerun = RunProcess(args);
  ASSERT_EQ(rerun.exit_code, 0) << rerun.output;
  EXPECT_EQ(CountRows(db, "matches"), 45);
  EXPECT_EQ(CountRows(db, "two_view_geometries"), 45);
  EXPECT_EQ(CountRows(db, "images"), 10);
}

}  // namespace
}  // namespace superncn
