// Decoding image files as COLMAP reads them, and whether their data is whole. OpenCV decodes a truncated or corrupted
// JPEG with only a libjpeg warning on stderr (the missing part grey), so a broken file would be encoded and written
// as if it were an image.
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <stdexcept>
#include <string>

#include "util/input_error.h"

namespace superncn {

// An image file that cannot be used: missing, undecodable, or a JPEG whose data is corrupt or truncated. A problem of
// the data, not of the call (that is std::invalid_argument); the message names the file. Python raises it as
// superncn.ImageDataError, a ValueError.
class ImageDataError : public InputError {
 public:
  using InputError::InputError;
};

// For a JPEG file (by its SOI marker): the decoder's first error or corrupt-data warning ("Premature end of JPEG
// file", "Corrupt JPEG data: ...") when it decodes the whole entropy-coded data, std::nullopt when the data is whole.
// Files that are not JPEGs give std::nullopt (OpenCV's decoders report their own failures).
std::optional<std::string> JpegDataProblem(const std::string& path);

enum class ImageColour { kGray, kBgr };
// Decodes the stored pixel grid as COLMAP does (the EXIF orientation is not applied, so keypoints and sizes agree
// with COLMAP's). Throws ImageDataError when it cannot be decoded.
cv::Mat DecodeImage(const std::string& path, ImageColour colour);
// DecodeImage, and also refuses (ImageDataError) a JPEG whose data is corrupt or truncated (JpegDataProblem); for
// images that were not checked before (the pipeline checks its images once, when it plans them).
cv::Mat DecodeCheckedImage(const std::string& path, ImageColour colour);

}  // namespace superncn
