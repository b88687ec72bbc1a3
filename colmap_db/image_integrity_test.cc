#include "colmap_db/image_integrity.h"

#include <gtest/gtest.h>
#include <jpeglib.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "tests/test_support.h"

namespace superncn {
namespace {

// A 64 x 48 JPEG in CMYK (as print workflows and some scanners write them), by libjpeg.
void WriteCmykJpeg(const std::string& path) {
  jpeg_compress_struct info;
  jpeg_error_mgr errors;
  info.err = jpeg_std_error(&errors);
  jpeg_create_compress(&info);
  FILE* file = std::fopen(path.c_str(), "wb");
  ASSERT_NE(file, nullptr);
  jpeg_stdio_dest(&info, file);
  info.image_width = 64;
  info.image_height = 48;
  info.input_components = 4;
  info.in_color_space = JCS_CMYK;
  jpeg_set_defaults(&info);
  jpeg_start_compress(&info, TRUE);
  std::vector<unsigned char> row(64 * 4);
  for (unsigned y = 0; y < 48; ++y) {
    for (unsigned x = 0; x < 64; ++x) {
      for (unsigned c = 0; c < 4; ++c) row[x * 4 + c] = static_cast<unsigned char>((x * 4 + y * 3 + c * 50) % 256);
    }
    JSAMPROW rows[1] = {row.data()};
    jpeg_write_scanlines(&info, rows, 1);
  }
  jpeg_finish_compress(&info);
  jpeg_destroy_compress(&info);
  std::fclose(file);
}

// A whole CMYK JPEG decodes and passes the integrity check (it was refused as corrupt: libjpeg has no CMYK to gray);
// the same file truncated is refused naming the problem.
TEST(ImageIntegrity, AWholeCmykJpegIsAcceptedAndATruncatedOneRefused) {
  testing::TempDir dir;
  const std::string path = dir.File("cmyk.jpg");
  WriteCmykJpeg(path);
  EXPECT_EQ(JpegDataProblem(path), std::nullopt);
  const cv::Mat gray = DecodeCheckedImage(path, ImageColour::kGray);
  EXPECT_EQ(gray.cols, 64);
  EXPECT_EQ(gray.rows, 48);
  const std::string bytes = testing::ReadFileBytes(path);
  std::ofstream(dir.File("cut.jpg"), std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 3);
  EXPECT_NE(JpegDataProblem(dir.File("cut.jpg")), std::nullopt);
  EXPECT_THROW(DecodeCheckedImage(dir.File("cut.jpg"), ImageColour::kGray), ImageDataError);
}

}  // namespace
}  // namespace superncn
