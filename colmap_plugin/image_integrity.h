// Whether an image file's data is whole. OpenCV decodes a truncated or corrupted JPEG with only a libjpeg warning on
// stderr (the missing part grey), so a broken file would be encoded and written as if it were an image.
#pragma once

#include <optional>
#include <string>

namespace superncn {

// For a JPEG file (by its SOI marker): the decoder's first error or corrupt-data warning ("Premature end of JPEG
// file", "Corrupt JPEG data: ...") when it decodes the whole entropy-coded data, std::nullopt when the data is whole.
// Files that are not JPEGs give std::nullopt (OpenCV's decoders report their own failures).
std::optional<std::string> JpegDataProblem(const std::string& path);

}  // namespace superncn
