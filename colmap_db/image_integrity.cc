#include "colmap_db/image_integrity.h"

#include <jpeglib.h>

#include <csetjmp>
#include <cstdio>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>
#include <vector>

namespace superncn {
namespace {

struct ErrorManager {
  jpeg_error_mgr base;
  std::jmp_buf jump;
  std::string first_problem;
};

void RecordMessage(j_common_ptr info) {
  auto* errors = reinterpret_cast<ErrorManager*>(info->err);
  if (!errors->first_problem.empty()) return;
  char text[JMSG_LENGTH_MAX];
  (*info->err->format_message)(info, text);
  errors->first_problem = text;
}

void OnError(j_common_ptr info) {
  RecordMessage(info);
  std::longjmp(reinterpret_cast<ErrorManager*>(info->err)->jump, 1);
}

// Level -1 is a warning: libjpeg's way of saying the data is corrupt but decoding goes on.
void OnMessage(j_common_ptr info, int level) {
  if (level < 0) RecordMessage(info);
}

}  // namespace

std::optional<std::string> JpegDataProblem(const std::string& path) {
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return std::nullopt;
  unsigned char soi[2] = {0, 0};
  if (std::fread(soi, 1, 2, file.get()) != 2 || soi[0] != 0xFF || soi[1] != 0xD8) return std::nullopt;
  std::rewind(file.get());
  jpeg_decompress_struct info;
  ErrorManager errors;
  info.err = jpeg_std_error(&errors.base);
  errors.base.error_exit = OnError;
  errors.base.emit_message = OnMessage;
  std::vector<unsigned char> row;
  if (setjmp(errors.jump) == 0) {
    jpeg_create_decompress(&info);
    jpeg_stdio_src(&info, file.get());
    jpeg_read_header(&info, TRUE);
    // 1/8 scale: the entropy-coded data is still decoded whole (that is where damage shows), at a fraction of the cost.
    info.scale_num = 1;
    info.scale_denom = 8;
    // libjpeg converts CMYK and YCCK to no gray; those decode in their own space (OpenCV and COLMAP read them).
    if (info.jpeg_color_space != JCS_CMYK && info.jpeg_color_space != JCS_YCCK) info.out_color_space = JCS_GRAYSCALE;
    jpeg_start_decompress(&info);
    row.resize(static_cast<size_t>(info.output_width) * info.output_components);
    JSAMPROW rows[1] = {row.data()};
    while (info.output_scanline < info.output_height) jpeg_read_scanlines(&info, rows, 1);
    jpeg_finish_decompress(&info);
  }
  jpeg_destroy_decompress(&info);
  if (errors.first_problem.empty()) return std::nullopt;
  return errors.first_problem;
}

cv::Mat DecodeImage(const std::string& path, ImageColour colour) {
  const int flags =
      (colour == ImageColour::kGray ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR) | cv::IMREAD_IGNORE_ORIENTATION;
  cv::Mat image = cv::imread(path, flags);
  if (image.empty()) throw ImageDataError(path + ": cannot decode image (missing, corrupt or unsupported format)");
  return image;
}

cv::Mat DecodeCheckedImage(const std::string& path, ImageColour colour) {
  cv::Mat image = DecodeImage(path, colour);
  if (const auto problem = JpegDataProblem(path)) {
    throw ImageDataError(path + ": corrupt or truncated JPEG (" + *problem + ")");
  }
  return image;
}

}  // namespace superncn
