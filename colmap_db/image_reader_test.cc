#include "colmap_db/image_reader.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "colmap_db/image_integrity.h"
#include "tests/test_support.h"
#include "util/image_files.h"

namespace superncn {
namespace {

void WriteImage(const std::string& path, int w, int h) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(10, 20, 30));
  ASSERT_TRUE(cv::imwrite(path, img));
}

// The size stays the stored one (COLMAP ignores the tag); the orientation is read for the network's upright view.
TEST(ImageReader, ReadsTheExifOrientationAndKeepsTheStoredSize) {
  testing::TempDir dir;
  WriteImage(dir.File("plain.jpg"), 32, 24);
  const std::string jpeg = testing::ReadFileBytes(dir.File("plain.jpg"));
  EXPECT_EQ(ReadExifOrientation(dir.File("plain.jpg")), 1);
  for (int orientation : {3, 6, 8}) {
    const std::string name = "o" + std::to_string(orientation) + ".jpg";
    std::ofstream(dir.File(name), std::ios::binary) << testing::WithExifOrientation(jpeg, orientation);
    const ImageFileInfo info = ReadImageFileInfo(dir.path(), name);
    EXPECT_EQ(info.exif_orientation, orientation);
    EXPECT_EQ(info.width, 32);
    EXPECT_EQ(info.height, 24);
  }
}

TEST(ImageReader, NamesACorruptImage) {
  testing::TempDir dir;
  std::ofstream(dir.File("bad.jpg")) << "not a jpeg";
  try {
    ReadImageFileInfo(dir.path(), "bad.jpg");
    ADD_FAILURE();
  } catch (const ImageDataError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.jpg: cannot decode"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadImageFileInfo(dir.path(), "missing.jpg"), ImageDataError);
}

TEST(ImageReader, PlansCamerasAsColmapDoes) {
  testing::TempDir dir;
  WriteImage(dir.File("a.png"), 100, 50);
  WriteImage(dir.File("b.png"), 80, 60);
  const std::vector<ImageFileInfo> files = {ReadImageFileInfo(dir.path(), "a.png"),
                                            ReadImageFileInfo(dir.path(), "b.png")};
  ImageReaderOptions o;
  ImagePlan plan = PlanImages(nullptr, o, files);
  ASSERT_EQ(plan.new_cameras.size(), 2u);
  EXPECT_EQ(plan.new_cameras[0].params, (std::vector<double>{120, 50, 25, 0}));  // 1.2 x max(w, h)
  EXPECT_FALSE(plan.new_cameras[0].prior_focal_length);

  o.camera_model = "PINHOLE";
  o.camera_params = "100, 101, 40, 30";
  plan = PlanImages(nullptr, o, files);
  EXPECT_EQ(plan.new_cameras[1].params, (std::vector<double>{100, 101, 40, 30}));
  EXPECT_TRUE(plan.new_cameras[1].prior_focal_length);

  o.camera_params = "1,2";
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.camera_params.clear();
  o.camera_model = "NOT_A_MODEL";
  EXPECT_THROW(o.Check(), std::invalid_argument);

  ImageReaderOptions single;
  single.single_camera = true;
  EXPECT_THROW(PlanImages(nullptr, single, files), std::invalid_argument);  // two sizes
}

TEST(ImageReader, AnExistingImageOfAnotherSizeIsAnErrorNamingBoth) {
  testing::TempDir dir;
  WriteImage(dir.File("a.png"), 100, 50);
  Database db = Database::Create(dir.File("db.db"));
  Camera c;
  c.width = 200;
  c.height = 100;
  c.params = {240, 100, 50, 0};
  db.WriteImage(Image{-1, "a.png", db.WriteCamera(c)});
  try {
    PlanImages(&db, ImageReaderOptions{}, {ReadImageFileInfo(dir.path(), "a.png")});
    ADD_FAILURE();
  } catch (const DatabaseError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("200x100"), std::string::npos) << what;
    EXPECT_NE(what.find("100x50"), std::string::npos) << what;
  }
}

TEST(ImageReader, ReadsTheExifFocalLengthOfARealPhoto) {
  SUPERNCN_REQUIRE_SHARED_DATA(folder, "sfm/openmvg_sceaux_castle/images");
  const auto names = ListImageNames(folder);
  ASSERT_FALSE(names.empty());
  const ImageFileInfo info = ReadImageFileInfo(folder, names.front());
  ASSERT_TRUE(info.exif_focal_px.has_value()) << "no EXIF focal length in " << info.path;
  // K.txt of this collection: f = 2905.88 px at 2832x2128.
  EXPECT_NEAR(*info.exif_focal_px, 2905.88, 0.15 * 2905.88);
}

}  // namespace
}  // namespace superncn
