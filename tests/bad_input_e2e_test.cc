// Issue 21's holes in the README's guarantees, one regression test each: a second writer, names COLMAP cannot take,
// symlinked images, broken JPEGs, a bad colmap binary, impossible camera values, names outside the image folder and
// absurd thread counts. Each checks the clear error and that the database is byte-identical (or not created).
// Untrained weights at 320 px keep them quick; the real colmap binary runs where verification does.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "colmap_db/database.h"
#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {
namespace fs = std::filesystem;
using testing::CountRows;

std::string MatchBinary() { return testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match"; }

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
    photo_a_ = images + "/02928139_3448003521.jpg";
    photo_b_ = images + "/03903474_1471484089.jpg";
    images_ = dir_.File("images");
    fs::create_directories(images_);
  }
  std::vector<std::string> Args(const std::string& db, const std::string& image_path) const {
    return {MatchBinary(),
            "--database_path",
            db,
            "--image_path",
            image_path,
            "--max_image_size",
            "320",
            "--allow_untrained",
            "--weights",
            "",
            "--keypoint_adaptation_warps",
            "0"};
  }
  // Two photos in images_ as a.jpg and b.jpg.
  void CopyTwoPhotos() {
    fs::copy_file(photo_a_, images_ + "/a.jpg");
    fs::copy_file(photo_b_, images_ + "/b.jpg");
  }
  // A database that a first run (without verification) has written; returns that run's arguments.
  std::vector<std::string> WrittenDatabase(const std::string& db) {
    CopyTwoPhotos();
    auto args = Args(db, images_);
    args.push_back("--skip_verification");
    const ProcessResult r = RunProcess(args);
    EXPECT_EQ(r.exit_code, 0) << r.Tail(20);
    return args;
  }
  // Runs args, expects a failure whose output holds `message`, and the database as `before` ("" = absent).
  void ExpectRefused(const std::vector<std::string>& args, const std::string& db, const std::string& message) {
    const std::string before = testing::ReadFileBytes(db);
    const bool existed = fs::exists(db);
    const ProcessResult r = RunProcess(args);
    EXPECT_NE(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(message), std::string::npos) << r.output;
    EXPECT_EQ(fs::exists(db), existed) << message;
    EXPECT_EQ(testing::ReadFileBytes(db), before) << message;
    EXPECT_FALSE(fs::exists(db + ".lock")) << "the writer lock file stayed behind";
  }
  testing::TempDir dir_;
  std::string photo_a_, photo_b_, images_;
};

// Case 2: the writer lock is held (here by the test itself) for a whole run; a second writer is refused at once.
TEST_F(BadInput, ASecondWriterIsRefusedNamingTheHolder) {
  const std::string db = dir_.File("db.db");
  auto args = WrittenDatabase(db);
  EXPECT_FALSE(fs::exists(db + ".lock")) << "the lock file is removed when the run ends";
  const int fd = open((db + ".lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string pid = std::to_string(getpid()) + "\n";
  ASSERT_EQ(write(fd, pid.data(), pid.size()), static_cast<ssize_t>(pid.size()));
  const std::string before = testing::ReadFileBytes(db);
  args.push_back("--overwrite");  // it would write
  const ProcessResult r = RunProcess(args);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("another process (pid " + std::to_string(getpid()) + ") is writing this database"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(testing::ReadFileBytes(db), before);
  close(fd);
  unlink((db + ".lock").c_str());
}

// Case 3: names with spaces cannot reach COLMAP's pairs list, so they are refused before anything is written.
TEST_F(BadInput, NamesWithSpacesAreRefusedBeforeWritingUnlessVerificationIsSkipped) {
  fs::copy_file(photo_a_, images_ + "/a b.jpg");
  fs::copy_file(photo_b_, images_ + "/c.jpg");
  const std::string db = dir_.File("db.db");
  ExpectRefused(Args(db, images_), db, "image name 'a b.jpg' contains a space");
  auto skip = Args(db, images_);
  skip.push_back("--skip_verification");
  const ProcessResult r = RunProcess(skip);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(20);
  EXPECT_EQ(CountRows(db, "images"), 2);
}

// Case 4: a symlinked image is stored under its listed name; two links to one file are two images.
TEST_F(BadInput, SymlinkedImagesKeepTheNamesTheyAreListedUnder) {
  fs::create_directories(dir_.File("elsewhere"));
  fs::copy_file(photo_a_, dir_.File("elsewhere/x.jpg"));
  fs::create_symlink("../elsewhere/x.jpg", images_ + "/link_a.jpg");
  fs::create_symlink("../elsewhere/x.jpg", images_ + "/link_b.jpg");
  const std::string db = dir_.File("db.db");
  auto args = Args(db, images_);
  args.push_back("--skip_verification");
  const ProcessResult r = RunProcess(args);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(20);
  const Database database = Database::Open(db, Database::Mode::kReadOnly);
  EXPECT_TRUE(database.ReadImageWithName("link_a.jpg"));
  EXPECT_TRUE(database.ReadImageWithName("link_b.jpg"));
  EXPECT_EQ(CountRows(db, "images"), 2);
}

// Case 5: truncated and corrupted JPEGs decode with only a libjpeg warning; they are refused, naming the file.
TEST_F(BadInput, BrokenJpegsAreRefusedBeforeWriting) {
  const std::string bytes = testing::ReadFileBytes(photo_a_);
  ASSERT_GT(bytes.size(), 10000u);
  std::string corrupted = bytes;
  for (size_t i = 0; i < 200; ++i) corrupted[bytes.size() / 2 + i] = static_cast<char>(0xFF);
  const std::vector<std::pair<std::string, std::string>> cases = {{"third.jpg", bytes.substr(0, bytes.size() / 3)},
                                                                  {"header.jpg", bytes.substr(0, 700)},
                                                                  {"corrupt.jpg", corrupted}};
  const std::string db = dir_.File("db.db");
  for (const auto& [name, content] : cases) {
    const std::string folder = dir_.File("case_" + name);
    fs::create_directories(folder);
    fs::copy_file(photo_b_, folder + "/good.jpg");
    std::ofstream(folder + "/" + name, std::ios::binary) << content;
    auto args = Args(db, folder);
    args.push_back("--skip_verification");
    ExpectRefused(args, db, name + ": ");
  }
}

// Case 6: a colmap binary that cannot run is found before the database is created.
TEST_F(BadInput, ABadColmapPathIsFoundBeforeWriting) {
  CopyTwoPhotos();
  const std::string db = dir_.File("db.db");
  auto args = Args(db, images_);
  args.insert(args.end(), {"--colmap_path", dir_.File("no_such_colmap")});
  ExpectRefused(args, db, "no_such_colmap");
}

// Cases 7 and 8: impossible camera values, names outside the image folder and absurd thread counts.
TEST_F(BadInput, ImpossibleValuesAreRefusedBeforeWriting) {
  CopyTwoPhotos();
  const std::string db = dir_.File("db.db");
  auto with = [&](std::vector<std::string> extra) {
    auto args = Args(db, images_);
    args.push_back("--skip_verification");
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  ExpectRefused(with({"--camera_model", "SIMPLE_RADIAL", "--camera_params", "nan,100,100,0"}), db, "not finite");
  ExpectRefused(with({"--camera_model", "SIMPLE_RADIAL", "--camera_params", "-500,100,100,0"}), db,
                "focal length -500");
  ExpectRefused(with({"--camera_model", "SIMPLE_RADIAL", "--camera_params", "500,100000,100,0"}), db, "lies outside");
  ExpectRefused(with({"--num_threads", "100000"}), db, "num_threads must be -1 (all cores) or in [1, 256]");
  ExpectRefused(with({"--num_threads", "0"}), db, "num_threads must be -1 (all cores) or in [1, 256]");
  std::ofstream(dir_.File("list.txt")) << "a.jpg\n../images/b.jpg\n";
  ExpectRefused(with({"--image_list_path", dir_.File("list.txt")}), db,
                "image name '../images/b.jpg' is not a name inside the image folder");
}

// Case 8: a database that cannot be written is refused before the images are encoded.
TEST_F(BadInput, AnUnwritableDatabaseIsRefusedBeforeEncoding) {
  if (geteuid() == 0) GTEST_SKIP() << "root writes read-only files: this case needs an unprivileged user";
  const std::string db = dir_.File("db.db");
  auto args = WrittenDatabase(db);
  fs::permissions(db, fs::perms::owner_read | fs::perms::group_read | fs::perms::others_read);
  args.push_back("--overwrite");
  const ProcessResult r = RunProcess(args);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("the database is not writable"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("extracting images"), std::string::npos) << "it encoded before refusing: " << r.output;
}

// Issue 36: a database with COLMAP's SIFT keypoints of the same images, without --overwrite, was refused only at
// import, after extraction, matching and refinement had written their files. Refused before the first file now;
// with --overwrite the run replaces them.
TEST_F(BadInput, KeypointsOfAnotherToolAreRefusedBeforeTheFirstFileUnlessOverwrite) {
  CopyTwoPhotos();
  const std::string db = dir_.File("sift.db");
  const ProcessResult sift = RunProcess({"colmap", "feature_extractor", "--database_path", db, "--image_path", images_,
                                         "--SiftExtraction.use_gpu", "0", "--SiftExtraction.max_image_size", "320",
                                         "--SiftExtraction.num_threads", "1"});
  ASSERT_EQ(sift.exit_code, 0) << sift.Tail(20);
  ASSERT_EQ(testing::CountRows(db, "keypoints"), 2);
  ExpectRefused(Args(db, images_), db, "image 'a.jpg' already has");
  for (const std::string file : {"sift.features.h5", "sift.matches.h5", "sift.refined.h5"}) {
    EXPECT_FALSE(fs::exists(dir_.File(file))) << file << " was written before the refusal";
  }
  auto overwrite = Args(db, images_);
  overwrite.insert(overwrite.end(), {"--overwrite", "--skip_verification"});
  const ProcessResult replaced = RunProcess(overwrite);
  EXPECT_EQ(replaced.exit_code, 0) << replaced.Tail(20);
  EXPECT_EQ(testing::CountRows(db, "matches"), 1);
}

}  // namespace
}  // namespace superncn
