#include "colmap_db/database.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

using testing::TempDir;

void ExecSql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  ASSERT_EQ(rc, SQLITE_OK) << (err ? err : "");
  sqlite3_close(db);
}

std::vector<uint32_t> RawMatchBlob(const std::string& path, pair_t pair_id) {
  sqlite3* db = nullptr;
  sqlite3_open(path.c_str(), &db);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "SELECT data FROM matches WHERE pair_id=?", -1, &stmt, nullptr);
  sqlite3_bind_int64(stmt, 1, pair_id);
  std::vector<uint32_t> out;
  if (sqlite3_step(stmt) == SQLITE_ROW) {
    out.resize(sqlite3_column_bytes(stmt, 0) / 4);
    std::memcpy(out.data(), sqlite3_column_blob(stmt, 0), out.size() * 4);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
  return out;
}

Camera MakeCamera() {
  Camera c;
  c.model = CameraModel::kSimpleRadial;
  c.width = 640;
  c.height = 480;
  c.params = {768, 320, 240, 0};
  return c;
}

TEST(Database, CreateWritesTheColmap38Schema) {
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  EXPECT_EQ(db.schema(), SchemaVersion::kColmap38);
  EXPECT_EQ(db.user_version(), 3800);
  EXPECT_THROW(Database::Create(dir.File("a.db")), DatabaseError);
}

// A process killed at any moment of Create leaves no database or a whole COLMAP one (SQLite makes an empty file
// first, which COLMAP opens and a rerun refused): kills at spread-out moments of a loop of creations.
TEST(Database, AKillDuringCreateLeavesNoDatabaseOrAWholeOne) {
  TempDir dir;
  const std::string path = dir.File("db.db");
  int found_whole = 0, found_none = 0;
  for (int attempt = 0; attempt < 40; ++attempt) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      for (;;) {
        std::remove(path.c_str());
        try {
          Database::Create(path);
        } catch (...) {
          _exit(3);
        }
      }
    }
    usleep(2000 + 700 * attempt);  // spread over the loop's phases
    kill(child, SIGKILL);
    int status = 0;
    waitpid(child, &status, 0);
    ASSERT_TRUE(WIFSIGNALED(status)) << "the creating loop failed by itself";
    if (!std::filesystem::exists(path)) {
      ++found_none;
      continue;
    }
    EXPECT_EQ(Database::Open(path, Database::Mode::kReadOnly).schema(), SchemaVersion::kColmap38) << attempt;
    ++found_whole;
  }
  EXPECT_EQ(found_whole + found_none, 40);
  // A leftover of a killed creation does not stand in the way.
  std::filesystem::remove(path);
  { std::ofstream(path + ".creating") << "half"; }
  EXPECT_EQ(Database::Create(path).schema(), SchemaVersion::kColmap38);
  EXPECT_FALSE(std::filesystem::exists(path + ".creating"));
}

TEST(Database, OpensAFileCreatedByTheRealColmap) {
  TempDir dir;
  const std::string path = dir.File("colmap.db");
  const ProcessResult r = RunProcess({"colmap", "database_creator", "--database_path", path});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  Database db = Database::Open(path, Database::Mode::kReadWrite);
  EXPECT_EQ(db.schema(), SchemaVersion::kColmap38);
  EXPECT_EQ(db.user_version(), 3800);
  const camera_t cam = db.WriteCamera(MakeCamera());
  const image_t img = db.WriteImage(Image{-1, "a.jpg", cam});
  db.WriteKeypoints(img, Keypoints{2, {1.5f, 2.5f}});
  EXPECT_EQ(db.ReadKeypoints(img).rows(), 1);
  EXPECT_EQ(db.ReadImageWithName("a.jpg")->camera_id, cam);
}

TEST(Database, RoundTripsEveryBlob) {
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  const camera_t cam = db.WriteCamera(MakeCamera());
  const auto camera = db.ReadCamera(cam);
  ASSERT_TRUE(camera);
  EXPECT_EQ(camera->params, MakeCamera().params);
  EXPECT_EQ(camera->width, 640);
  const image_t a = db.WriteImage(Image{-1, "a.jpg", cam});
  const image_t b = db.WriteImage(Image{-1, "sub/b.jpg", cam});
  const image_t c = db.WriteImage(Image{-1, "c.jpg", cam});
  for (int cols : {2, 4, 6}) {
    Keypoints kp{cols, {}};
    for (int i = 0; i < 3 * cols; ++i) kp.data.push_back(0.25f * i);
    const image_t id = db.WriteImage(Image{-1, "k" + std::to_string(cols) + ".jpg", cam});
    db.WriteKeypoints(id, kp);
    const Keypoints back = db.ReadKeypoints(id);
    EXPECT_EQ(back.cols, cols);
    EXPECT_EQ(back.data, kp.data);
  }
  EXPECT_THROW(db.WriteKeypoints(a, Keypoints{3, {1, 2, 3}}), DatabaseError);
  Descriptors d;
  d.rows = 2;
  d.cols = 3;
  d.data_u8 = {1, 2, 3, 250, 251, 252};
  db.WriteDescriptors(a, d);
  const Descriptors dback = db.ReadDescriptors(a);
  EXPECT_FALSE(dback.is_float);
  EXPECT_EQ(dback.data_u8, d.data_u8);
  const FeatureMatches m = {{0, 5}, {1, 7}, {4, 2}};
  db.WriteMatches(b, a, m);  // b > a: stored swapped
  EXPECT_EQ(db.ReadMatches(b, a), m);
  const FeatureMatches swapped = {{5, 0}, {7, 1}, {2, 4}};
  EXPECT_EQ(db.ReadMatches(a, b), swapped);
  EXPECT_TRUE(db.ExistsMatches(a, b));
  EXPECT_FALSE(db.ExistsMatches(a, c));
  TwoViewGeometry g;
  g.config = TwoViewConfig::kCalibrated;
  g.inlier_matches = {{0, 5}};
  g.F = std::array<double, 9>{1, 2, 3, 4, 5, 6, 7, 8, 9};
  g.H = std::array<double, 9>{2, 0, 1, 0, 2, 3, 0, 0, 1};
  g.qvec = std::array<double, 4>{std::cos(0.1), 0, std::sin(0.1), 0};
  g.tvec = std::array<double, 3>{1, 2, 3};
  db.WriteTwoViewGeometry(b, a, g);
  const auto gback = db.ReadTwoViewGeometry(b, a);
  ASSERT_TRUE(gback);
  EXPECT_EQ(gback->config, TwoViewConfig::kCalibrated);
  EXPECT_EQ(gback->inlier_matches, g.inlier_matches);
  for (int i = 0; i < 9; ++i) {
    EXPECT_NEAR((*gback->F)[i], (*g.F)[i], 1e-12);
    EXPECT_NEAR((*gback->H)[i], (*g.H)[i], 1e-12);
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR((*gback->tvec)[i], (*g.tvec)[i], 1e-12);
  // Stored in (a, b) orientation: F transposed.
  const auto stored = db.ReadTwoViewGeometry(a, b);
  EXPECT_EQ((*stored->F)[1], 4);
  EXPECT_FALSE(db.ExistsTwoViewGeometry(a, c));
}

TEST(Database, PairIdPutsTheSmallerIdFirstAndSwapsColumns) {
  EXPECT_EQ(ImagePairToPairId(1, 2), 2147483647LL + 2);
  EXPECT_EQ(ImagePairToPairId(2, 1), ImagePairToPairId(1, 2));
  EXPECT_EQ(PairIdToImagePair(ImagePairToPairId(7, 3)), std::make_pair(image_t{3}, image_t{7}));
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  const camera_t cam = db.WriteCamera(MakeCamera());
  const image_t a = db.WriteImage(Image{-1, "a.jpg", cam});
  const image_t b = db.WriteImage(Image{-1, "b.jpg", cam});
  db.WriteMatches(b, a, {{10, 20}});  // idx 10 in b, 20 in a
  EXPECT_EQ(RawMatchBlob(dir.File("a.db"), ImagePairToPairId(a, b)), (std::vector<uint32_t>{20, 10}));
  EXPECT_EQ(db.ReadMatchedPairs(), (std::vector<std::pair<image_t, image_t>>{{a, b}}));
}

TEST(Database, TransactionRollsBackUnlessCommitted) {
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  {
    Database::Transaction t(&db);
    db.WriteCamera(MakeCamera());
  }
  EXPECT_EQ(db.NumRows("cameras"), 0);
  {
    Database::Transaction t(&db);
    db.WriteCamera(MakeCamera());
    t.Commit();
  }
  EXPECT_EQ(db.NumRows("cameras"), 1);
}

TEST(Database, Colmap310SchemaWithoutImagePriors) {
  TempDir dir;
  const std::string path = dir.File("310.db");
  ExecSql(path,
          "CREATE TABLE cameras (camera_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, model INTEGER NOT NULL, width "
          "INTEGER NOT NULL, height INTEGER NOT NULL, params BLOB, prior_focal_length INTEGER NOT NULL);"
          "CREATE TABLE images (image_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, name TEXT NOT NULL UNIQUE, "
          "camera_id INTEGER NOT NULL, CONSTRAINT image_id_check CHECK(image_id >= 0 and image_id < 2147483647), "
          "FOREIGN KEY(camera_id) REFERENCES cameras(camera_id));"
          "CREATE TABLE pose_priors (image_id INTEGER PRIMARY KEY NOT NULL, position BLOB, coordinate_system INTEGER "
          "NOT NULL, position_covariance BLOB);"
          "CREATE TABLE keypoints (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT "
          "NULL, data BLOB);"
          "CREATE TABLE descriptors (image_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT "
          "NULL, data BLOB);"
          "CREATE TABLE matches (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, "
          "data BLOB);"
          "CREATE TABLE two_view_geometries (pair_id INTEGER PRIMARY KEY NOT NULL, rows INTEGER NOT NULL, cols "
          "INTEGER NOT NULL, data BLOB, config INTEGER NOT NULL, F BLOB, E BLOB, H BLOB, qvec BLOB, tvec BLOB);"
          "PRAGMA user_version = 3900;");
  Database db = Database::Open(path, Database::Mode::kReadWrite);
  EXPECT_EQ(db.schema(), SchemaVersion::kColmap310);
  const camera_t cam = db.WriteCamera(MakeCamera());
  const image_t img = db.WriteImage(Image{-1, "a.jpg", cam});
  EXPECT_EQ(db.ReadImageWithName("a.jpg")->image_id, img);
}

void AddRigsAndFrames(const std::string& path) {
  ExecSql(path,
          "CREATE TABLE rigs (rig_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, ref_sensor_id INTEGER NOT NULL, "
          "ref_sensor_type INTEGER NOT NULL);"
          "CREATE TABLE rig_sensors (rig_id INTEGER NOT NULL, sensor_id INTEGER NOT NULL, sensor_type INTEGER NOT "
          "NULL, sensor_from_rig BLOB);"
          "CREATE TABLE frames (frame_id INTEGER PRIMARY KEY AUTOINCREMENT NOT NULL, rig_id INTEGER NOT NULL);"
          "CREATE TABLE frame_data (frame_id INTEGER NOT NULL, data_id INTEGER NOT NULL, sensor_id INTEGER NOT NULL, "
          "sensor_type INTEGER NOT NULL);");
}

TEST(Database, Colmap312WritesRigsAndFramesOnlyWhenTheDatabaseHasFrames) {
  TempDir dir;
  const std::string path = dir.File("312.db");
  Database::Create(path);
  AddRigsAndFrames(path);
  {
    Database db = Database::Open(path, Database::Mode::kReadWrite);
    EXPECT_EQ(db.schema(), SchemaVersion::kColmap312);
    const camera_t cam = db.WriteCamera(MakeCamera());
    db.WriteImage(Image{-1, "a.jpg", cam});
    EXPECT_EQ(db.NumRows("frames"), 0);  // COLMAP derives them itself
  }
  ExecSql(path,
          "INSERT INTO rigs(ref_sensor_id, ref_sensor_type) VALUES(1, 0); INSERT INTO frames(rig_id) VALUES(1);"
          "INSERT INTO frame_data VALUES(1, 1, 1, 0);");
  Database db = Database::Open(path, Database::Mode::kReadWrite);
  const image_t b = db.WriteImage(Image{-1, "b.jpg", 1});
  const camera_t cam2 = db.WriteCamera(MakeCamera());
  db.WriteImage(Image{-1, "c.jpg", cam2});
  EXPECT_EQ(db.NumRows("frames"), 3);
  EXPECT_EQ(db.NumRows("frame_data"), 3);
  EXPECT_EQ(db.NumRows("rigs"), 2);  // camera 1 reuses its rig, camera 2 gets one
  EXPECT_GT(b, 0);
}

TEST(Database, Colmap4StoresFloatDescriptorsWithType) {
  TempDir dir;
  const std::string path = dir.File("4.db");
  Database::Create(path);
  AddRigsAndFrames(path);
  ExecSql(path,
          "DROP TABLE descriptors; CREATE TABLE descriptors (image_id INTEGER PRIMARY KEY NOT NULL, type INTEGER "
          "NOT NULL, rows INTEGER NOT NULL, cols INTEGER NOT NULL, data BLOB); PRAGMA user_version = 4010000;");
  Database db = Database::Open(path, Database::Mode::kReadWrite);
  EXPECT_EQ(db.schema(), SchemaVersion::kColmap4);
  const image_t img = db.WriteImage(Image{-1, "a.jpg", db.WriteCamera(MakeCamera())});
  Descriptors d;
  d.rows = 1;
  d.cols = 3;
  d.is_float = true;
  d.data_f32 = {0.5f, -0.25f, 1.0f};
  db.WriteDescriptors(img, d);
  const Descriptors back = db.ReadDescriptors(img);
  EXPECT_TRUE(back.is_float);
  EXPECT_EQ(back.data_f32, d.data_f32);

  Database old = Database::Create(dir.File("38.db"));
  const image_t img38 = old.WriteImage(Image{-1, "a.jpg", old.WriteCamera(MakeCamera())});
  EXPECT_THROW(old.WriteDescriptors(img38, d), DatabaseError);
}

TEST(Database, RefusesADatabaseWhoseWriteLockIsHeld) {
  TempDir dir;
  const std::string path = dir.File("a.db");
  Database::Create(path);
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(path.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  try {
    Database::Open(path, Database::Mode::kReadWrite);
    ADD_FAILURE() << "a locked database was opened for writing";
  } catch (const DatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(Database::Open(path, Database::Mode::kReadOnly));
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  EXPECT_NO_THROW(Database::Open(path, Database::Mode::kReadWrite));
}

TEST(Database, RejectsFilesThatAreNotColmapDatabases) {
  TempDir dir;
  ExecSql(dir.File("other.db"), "CREATE TABLE foo(x INTEGER);");
  try {
    Database::Open(dir.File("other.db"), Database::Mode::kReadOnly);
    ADD_FAILURE();
  } catch (const DatabaseError& e) {
    EXPECT_NE(std::string(e.what()).find("not a COLMAP database"), std::string::npos) << e.what();
  }
  std::ofstream(dir.File("text.db")) << "this is not sqlite at all, just some text that is long enough to matter";
  EXPECT_THROW(Database::Open(dir.File("text.db"), Database::Mode::kReadOnly), DatabaseError);
  EXPECT_THROW(Database::Open(dir.File("missing.db"), Database::Mode::kReadOnly), DatabaseError);
}

TEST(Database, OverwriteDeletesTheFeaturesAndEveryPairOfAnImage) {
  TempDir dir;
  Database db = Database::Create(dir.File("a.db"));
  const camera_t cam = db.WriteCamera(MakeCamera());
  const image_t a = db.WriteImage(Image{-1, "a.jpg", cam});
  const image_t b = db.WriteImage(Image{-1, "b.jpg", cam});
  const image_t c = db.WriteImage(Image{-1, "c.jpg", cam});
  for (image_t i : {a, b, c}) db.WriteKeypoints(i, Keypoints{2, {1, 1, 2, 2}});
  db.WriteMatches(a, b, {{0, 0}});
  db.WriteMatches(c, b, {{0, 0}});
  db.WriteMatches(a, c, {{1, 1}});
  db.DeleteFeaturesAndMatchesOfImage(b);
  EXPECT_FALSE(db.ExistsKeypoints(b));
  EXPECT_FALSE(db.ExistsMatches(a, b));
  EXPECT_FALSE(db.ExistsMatches(b, c));
  EXPECT_TRUE(db.ExistsMatches(a, c));
  EXPECT_TRUE(db.ExistsKeypoints(a));
}

}  // namespace
}  // namespace superncn
