// The one place that converts between the network's pixel grid and COLMAP's convention.
//
// The network sees the image resized to net_width x net_height (multiples of 16); its pixel (u, v) has its centre at
// integer coordinates. COLMAP puts (0, 0) at the top-left corner of the original image, so the first pixel's
// centre is (0.5, 0.5). A network position p maps to COLMAP's x = (p + 0.5) / scale and back p = x * scale - 0.5.
#pragma once

#include <opencv2/core.hpp>

namespace superncn {

struct ResizeTransform {
  int original_width = 0;
  int original_height = 0;
  int net_width = 0;   // multiple of 16
  int net_height = 0;  // multiple of 16
  double scale_x() const { return static_cast<double>(net_width) / original_width; }
  double scale_y() const { return static_cast<double>(net_height) / original_height; }
};

// The network size for an image: long side max_image_size (never upscaled), both sides rounded to multiples of 16
// (at least 16).
ResizeTransform MakeResizeTransform(int width, int height, int max_image_size);

cv::Point2d NetworkToColmap(const ResizeTransform& t, const cv::Point2d& network_pixel);
cv::Point2d ColmapToNetwork(const ResizeTransform& t, const cv::Point2d& colmap_xy);
// The homography that resizes a from-sized image to a to-sized one, on grids with pixel centres at integers (the
// network's, OpenCV's warps): corners onto corners, x' = s (x + 0.5) - 0.5. Throws std::invalid_argument for an
// empty size.
cv::Matx33d GridScaling(cv::Size from, cv::Size to);

// EXIF orientation (1-8; 1: the stored pixels are upright). COLMAP stores keypoints in the stored pixel grid and
// ignores the tag; the network should see the photo upright. ToUpright turns the stored image upright as OpenCV's
// imread does; UprightToStored maps a point of the upright image to the stored grid, both in COLMAP's convention.
// Other values count as 1.
cv::Mat ToUpright(const cv::Mat& stored, int exif_orientation);
cv::Point2d UprightToStored(int exif_orientation, int stored_width, int stored_height, const cv::Point2d& upright_xy);
// A network position of an image extracted with its EXIF orientation (SuperNCNMatcher::Extract(stored, o), whose
// transform has the stored image's size) in COLMAP's convention of the stored grid.
cv::Point2d NetworkToStored(const ResizeTransform& stored_transform, int exif_orientation,
                            const cv::Point2d& network_pixel);

// A view of an image for a test-time search over the scales and in-plane rotations the network was not trained for:
// the image turned clockwise by quarter_turns x 90 degrees, then downscaled by `scale` (area interpolation).
struct ViewTransform {
  int quarter_turns = 0;  // 0-3, clockwise
  double scale = 1.0;     // (0, 1]: the view is never larger than the image
  // Throws std::invalid_argument naming the field.
  void Check() const;
};
// The view of `image` (each side at least 16 px).
cv::Mat ApplyViewTransform(const cv::Mat& image, const ViewTransform& t);
// A point of the view of a width x height image back in the image, both in COLMAP's convention.
cv::Point2d ViewToImage(const ViewTransform& t, int width, int height, const cv::Point2d& view_xy);

}  // namespace superncn
