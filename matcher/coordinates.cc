#include "matcher/coordinates.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <utility>

namespace superncn {

ResizeTransform MakeResizeTransform(int width, int height, int max_image_size) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("image size must be positive");
  if (max_image_size < 16) throw std::invalid_argument("max_image_size must be >= 16");
  const double scale = std::min(1.0, static_cast<double>(max_image_size) / std::max(width, height));
  auto round16 = [](double v) { return std::max(16, static_cast<int>(std::lround(v / 16.0)) * 16); };
  ResizeTransform t;
  t.original_width = width;
  t.original_height = height;
  t.net_width = round16(width * scale);
  t.net_height = round16(height * scale);
  // Rounding must not push the long side over the limit.
  while (std::max(t.net_width, t.net_height) > std::max(16, max_image_size)) {
    if (t.net_width >= t.net_height)
      t.net_width -= 16;
    else
      t.net_height -= 16;
  }
  return t;
}

cv::Point2d NetworkToColmap(const ResizeTransform& t, const cv::Point2d& p) {
  return {(p.x + 0.5) / t.scale_x(), (p.y + 0.5) / t.scale_y()};
}

cv::Point2d ColmapToNetwork(const ResizeTransform& t, const cv::Point2d& x) {
  return {x.x * t.scale_x() - 0.5, x.y * t.scale_y() - 0.5};
}

cv::Matx33d GridScaling(cv::Size from, cv::Size to) {
  if (from.width < 1 || from.height < 1 || to.width < 1 || to.height < 1) {
    throw std::invalid_argument("GridScaling needs non-empty sizes");
  }
  const double sx = static_cast<double>(to.width) / from.width, sy = static_cast<double>(to.height) / from.height;
  return {sx, 0, 0.5 * sx - 0.5, 0, sy, 0.5 * sy - 0.5, 0, 0, 1};
}

cv::Mat ToUpright(const cv::Mat& stored, int exif_orientation) {
  cv::Mat out;
  switch (exif_orientation) {
    case 2:
      cv::flip(stored, out, 1);
      break;
    case 3:
      cv::flip(stored, out, -1);
      break;
    case 4:
      cv::flip(stored, out, 0);
      break;
    case 5:
      cv::transpose(stored, out);
      break;
    case 6:
      cv::transpose(stored, out);
      cv::flip(out, out, 1);
      break;
    case 7:
      cv::transpose(stored, out);
      cv::flip(out, out, -1);
      break;
    case 8:
      cv::transpose(stored, out);
      cv::flip(out, out, 0);
      break;
    default:
      out = stored;
      break;
  }
  return out;
}

cv::Point2d UprightToStored(int exif_orientation, int w, int h, const cv::Point2d& p) {
  // The inverse of ToUpright's pixel map, e.g. 6 (transpose, then mirror): stored (x, y) -> upright (h - y, x).
  switch (exif_orientation) {
    case 2:
      return {w - p.x, p.y};
    case 3:
      return {w - p.x, h - p.y};
    case 4:
      return {p.x, h - p.y};
    case 5:
      return {p.y, p.x};
    case 6:
      return {p.y, h - p.x};
    case 7:
      return {w - p.y, h - p.x};
    case 8:
      return {w - p.y, p.x};
    default:
      return p;
  }
}

cv::Point2d NetworkToStored(const ResizeTransform& stored_transform, int exif_orientation, const cv::Point2d& p) {
  ResizeTransform upright = stored_transform;
  if (exif_orientation >= 5 && exif_orientation <= 8) {
    std::swap(upright.original_width, upright.original_height);
  }
  return UprightToStored(exif_orientation, stored_transform.original_width, stored_transform.original_height,
                         NetworkToColmap(upright, p));
}

namespace {

// The EXIF orientation whose upright image is the image turned clockwise by `quarter_turns` quarters.
int OrientationOfQuarterTurns(int quarter_turns) {
  static constexpr int kOrientation[4] = {1, 6, 3, 8};
  return kOrientation[quarter_turns];
}

cv::Size ViewSize(const ViewTransform& t, int width, int height) {
  if (t.quarter_turns % 2 == 1) std::swap(width, height);
  return {std::max(16, static_cast<int>(std::lround(width * t.scale))),
          std::max(16, static_cast<int>(std::lround(height * t.scale)))};
}

}  // namespace

void ViewTransform::Check() const {
  if (quarter_turns < 0 || quarter_turns > 3) throw std::invalid_argument("ViewTransform::quarter_turns must be 0-3");
  if (!(scale > 0 && scale <= 1)) throw std::invalid_argument("ViewTransform::scale must be in (0, 1]");
}

cv::Mat ApplyViewTransform(const cv::Mat& image, const ViewTransform& t) {
  t.Check();
  const cv::Mat turned = t.quarter_turns == 0 ? image : ToUpright(image, OrientationOfQuarterTurns(t.quarter_turns));
  const cv::Size size = ViewSize(t, image.cols, image.rows);
  if (size == turned.size()) return turned;
  cv::Mat out;
  cv::resize(turned, out, size, 0, 0, cv::INTER_AREA);
  return out;
}

cv::Point2d ViewToImage(const ViewTransform& t, int width, int height, const cv::Point2d& p) {
  t.Check();
  const cv::Size size = ViewSize(t, width, height);
  const int turned_width = t.quarter_turns % 2 == 1 ? height : width;
  const int turned_height = t.quarter_turns % 2 == 1 ? width : height;
  const cv::Point2d turned(p.x * turned_width / size.width, p.y * turned_height / size.height);
  return UprightToStored(OrientationOfQuarterTurns(t.quarter_turns), width, height, turned);
}

}  // namespace superncn
