// COLMAP text keypoint files and match lists (superncn_import --format colmap_text): any bytes give features,
// matches or an InputFileError naming the file, never a crash, a sanitizer report or an unbounded allocation.
#include <cstddef>
#include <cstdint>

#include "formats/colmap_text_format.h"
#include "fuzz/fuzz_input_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const std::string path = superncn::fuzz::WriteInputFile("colmap_text.txt", data + 1, size - 1);
  try {
    if (data[0] & 1) {
      superncn::ReadColmapTextMatches(path);
    } else {
      superncn::ReadColmapTextFeatures(path);
    }
  } catch (const superncn::InputFileError&) {
  }
  return 0;
}
