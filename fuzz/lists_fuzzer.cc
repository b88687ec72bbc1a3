// Pairs files (--pairs_path), image lists (--image_list_path) and the camera-parameter string (--camera_params with
// each camera model): any bytes give a result or std::invalid_argument naming the input, never a crash.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "colmap_db/image_reader.h"
#include "colmap_db/pairs.h"
#include "fuzz/fuzz_input_file.h"
#include "util/image_files.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const uint8_t mode = data[0] % 3;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    if (mode == 0) {
      const std::string path = superncn::fuzz::WriteInputFile("pairs.txt", data + 1, size - 1);
      superncn::ReadPairsFile(path, {"a.jpg", "b.jpg", "sub/c.png", "d.JPG"});
    } else if (mode == 1) {
      superncn::ReadImageList(superncn::fuzz::WriteInputFile("list.txt", data + 1, size - 1));
    } else {
      static const char* kModels[] = {"SIMPLE_PINHOLE",
                                      "PINHOLE",
                                      "SIMPLE_RADIAL",
                                      "RADIAL",
                                      "OPENCV",
                                      "OPENCV_FISHEYE",
                                      "FULL_OPENCV",
                                      "FOV",
                                      "SIMPLE_RADIAL_FISHEYE",
                                      "RADIAL_FISHEYE",
                                      "THIN_PRISM_FISHEYE"};
      superncn::ImageReaderOptions options;
      options.camera_model = kModels[(size - 1 + (text.empty() ? 0 : text[0])) % 11];
      options.camera_params = text;
      options.Check();
    }
  } catch (const std::invalid_argument&) {
  }
  return 0;
}
