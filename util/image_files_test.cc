#include "util/image_files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "tests/test_support.h"

namespace superncn {
namespace {

void Touch(const std::string& path) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream(path) << "x";
}

TEST(ImageFiles, ListsImagesRecursivelySortedByTheirRelativeNames) {
  testing::TempDir dir;
  Touch(dir.File("b.png"));
  Touch(dir.File("sub/a.JPG"));
  Touch(dir.File("sub/deeper/c.tiff"));
  Touch(dir.File("notes.txt"));
  Touch(dir.File("sub/d.jpg.txt"));
  const std::vector<std::string> expected = {"b.png", "sub/a.JPG", "sub/deeper/c.tiff"};
  EXPECT_EQ(ListImageNames(dir.path()), expected);
  EXPECT_EQ(ListImageNames(dir.path() + "/"), expected);  // a trailing slash names the same folder
  try {
    ListImageNames(dir.File("missing"));
    FAIL() << "a missing folder was listed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("missing: image folder does not exist"), std::string::npos) << e.what();
  }
}

TEST(ImageFiles, ReadsAListAndNamesTheLineOfABadName) {
  testing::TempDir dir;
  std::ofstream(dir.File("list.txt")) << "# held out\na.jpg\r\n\nsub/b.png  \n";
  EXPECT_EQ(ReadImageList(dir.File("list.txt")), (std::vector<std::string>{"a.jpg", "sub/b.png"}));
  std::ofstream(dir.File("bad.txt")) << "a.jpg\nmy photo.jpg\n";
  try {
    ReadImageList(dir.File("bad.txt"));
    FAIL() << "a name with a space was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("bad.txt:2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ReadImageList(dir.File("none.txt")), std::invalid_argument);
  // The empty file's fingerprint is the offset basis; one byte changes it; a missing file is named. (The values are
  // those the stamps of existing files carry: a changed hash would refuse every file as another model's.)
  std::ofstream(dir.File("empty.bin"));
  std::ofstream(dir.File("a.bin")) << "a";
  EXPECT_EQ(FileFingerprint(dir.File("empty.bin")), "14650fb0739d0383");
  EXPECT_EQ(FileFingerprint(dir.File("a.bin")), "44bd8ad473cd9906");
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { FileFingerprint(dir.File("none.bin")); }).find("none.bin"),
            std::string::npos);
  // A name listed twice would be extracted twice (the second write of its entry fails after the first).
  std::ofstream(dir.File("twice.txt")) << "a.jpg\nb.jpg\na.jpg\n";
  EXPECT_EQ(testing::ErrorOf<std::invalid_argument>([&] { ReadImageList(dir.File("twice.txt")); }),
            dir.File("twice.txt") + ":3: image 'a.jpg' is listed again (first on line 1)");
}

}  // namespace
}  // namespace superncn
