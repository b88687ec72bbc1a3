#include "colmap_db/show_matches.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "colmap_db/database.h"
#include "colmap_db/image_integrity.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

namespace fs = std::filesystem;

// Two real webcam frames and a database with 2 keypoints each: match 0 verified, match 1 not. The keypoints sit at
// COLMAP pixel centres on one row each, so every line is horizontal on whole picture pixels.
class ShowMatchesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SUPERNCN_REQUIRE_SHARED_DATA(webcam, "train/webcam/courbevoie");
    fs::create_directories(dir_.File("images"));
    for (const char* name : {"20131007_155702.jpg", "20131016_075706.jpg"}) {
      fs::copy_file(webcam + "/" + name, dir_.File("images/") + name);
    }
    image_ = cv::imread(dir_.File("images/20131007_155702.jpg"));
    Database db = Database::Create(dir_.File("db.db"));
    Camera camera;
    camera.width = image_.cols;
    camera.height = image_.rows;
    camera.params = {500.0, image_.cols / 2.0, image_.rows / 2.0, 0.0};
    const camera_t camera_id = db.WriteCamera(camera);
    const image_t a = db.WriteImage({-1, "20131007_155702.jpg", camera_id});
    const image_t b = db.WriteImage({-1, "20131016_075706.jpg", camera_id});
    db.WriteKeypoints(a, {2, {100.5f, 50.5f, 100.5f, 150.5f}});
    db.WriteKeypoints(b, {2, {200.5f, 50.5f, 300.5f, 150.5f}});
    db.WriteMatches(a, b, {{0, 0}, {1, 1}});
    TwoViewGeometry geometry;
    geometry.config = TwoViewConfig::kUncalibrated;
    geometry.inlier_matches = {{0, 0}};
    db.WriteTwoViewGeometry(a, b, geometry);
    options_.database_path = dir_.File("db.db");
    options_.image_path = dir_.File("images");
    options_.image_name1 = "20131007_155702.jpg";
    options_.image_name2 = "20131016_075706.jpg";
    options_.max_side = std::max(image_.cols, image_.rows);  // scale 1
    options_.output_path = dir_.File("pair.png");
  }

  testing::TempDir dir_;
  cv::Mat image_;
  ShowMatchesOptions options_;
};

constexpr int kTitle = 28;

TEST_F(ShowMatchesTest, DrawsInliersGreenAndOutliersRedSideBySide) {
  const std::string before = testing::ReadFileBytes(options_.database_path);
  const ShowMatchesSummary s = ShowMatches(options_);
  EXPECT_EQ(s.num_keypoints1, 2);
  EXPECT_EQ(s.num_matches, 2);
  EXPECT_EQ(s.num_inliers, 1);
  const cv::Mat picture = cv::imread(options_.output_path);
  ASSERT_FALSE(picture.empty());
  EXPECT_EQ(picture.cols, 2 * image_.cols);
  EXPECT_EQ(picture.rows, kTitle + image_.rows);
  // COLMAP's (100.5, 50.5) is pixel (100, 50): the inlier line runs along picture row 50, the outlier along 150.
  const cv::Vec3b inlier = picture.at<cv::Vec3b>(kTitle + 50, image_.cols / 2);
  const cv::Vec3b outlier = picture.at<cv::Vec3b>(kTitle + 150, image_.cols / 2);
  EXPECT_GT(inlier[1], 150);
  EXPECT_LT(inlier[2], 110);
  EXPECT_GT(outlier[2], 170);
  EXPECT_LT(outlier[1], 110);
  // Off the lines the image is unchanged (PNG is lossless).
  EXPECT_EQ(picture.at<cv::Vec3b>(kTitle + 100, 10), image_.at<cv::Vec3b>(100, 10));
  EXPECT_EQ(testing::ReadFileBytes(options_.database_path), before);  // read only
}

TEST_F(ShowMatchesTest, VerifiedOnlyLeavesTheOutlierOut) {
  options_.verified_only = true;
  ShowMatches(options_);
  const cv::Mat picture = cv::imread(options_.output_path);
  EXPECT_EQ(picture.at<cv::Vec3b>(kTitle + 150, image_.cols / 2), image_.at<cv::Vec3b>(150, image_.cols / 2));
  EXPECT_GT(picture.at<cv::Vec3b>(kTitle + 50, image_.cols / 2)[1], 150);
}

TEST_F(ShowMatchesTest, BadInputNamesTheFileOrImageAndWritesNothing) {
  options_.image_name2 = "no_such.jpg";
  EXPECT_NE(
      testing::ErrorOf<std::invalid_argument>([&] { ShowMatches(options_); }).find("no image named 'no_such.jpg'"),
      std::string::npos);
  options_.image_name2 = "20131016_075706.jpg";
  fs::remove(dir_.File("images/20131016_075706.jpg"));
  EXPECT_NE(testing::ErrorOf<ImageDataError>([&] {
              ShowMatches(options_);
            }).find("images/20131016_075706.jpg: cannot decode image"),
            std::string::npos);
  options_.database_path = dir_.File("missing.db");
  EXPECT_NE(
      testing::ErrorOf<std::invalid_argument>([&] { ShowMatches(options_); }).find("missing.db: no such database"),
      std::string::npos);
  EXPECT_FALSE(fs::exists(options_.output_path));
  options_.max_side = 10;
  EXPECT_THROW(options_.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
