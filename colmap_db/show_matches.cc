#include "colmap_db/show_matches.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <stdexcept>

#include "colmap_db/database.h"
#include "colmap_db/image_integrity.h"

namespace superncn {
namespace {

const cv::Scalar kInlier(60, 200, 60), kOutlier(60, 60, 230), kKeypoint(230, 200, 40);  // BGR

struct PictureImage {
  cv::Mat bgr;   // scaled to the picture
  double scale;  // picture pixels per image pixel
};

PictureImage LoadScaled(const std::string& path, int max_side) {
  cv::Mat img = DecodeImage(path, ImageColour::kBgr);
  const double scale = std::min(1.0, static_cast<double>(max_side) / std::max(img.cols, img.rows));
  if (scale < 1.0) cv::resize(img, img, cv::Size(), scale, scale, cv::INTER_AREA);
  return {img, scale};
}

// A keypoint in COLMAP's convention ((0,0) = top-left corner of the image) as a pixel position of the picture,
// whose pixel centres are at integers; x_offset places the second image.
cv::Point2f ToPicture(const Keypoints& k, uint32_t i, double scale, int x_offset) {
  const float x = k.data[static_cast<size_t>(i) * k.cols], y = k.data[static_cast<size_t>(i) * k.cols + 1];
  return {static_cast<float>(x * scale - 0.5 + x_offset), static_cast<float>(y * scale - 0.5)};
}

Image RequireImage(const Database& db, const std::string& name, const std::string& db_path) {
  const std::optional<Image> image = db.ReadImageWithName(name);
  if (!image) throw std::invalid_argument(db_path + ": no image named '" + name + "'");
  return *image;
}

}  // namespace

void ShowMatchesOptions::Check() const {
  if (database_path.empty()) throw std::invalid_argument("ShowMatchesOptions::database_path is required");
  if (image_path.empty()) throw std::invalid_argument("ShowMatchesOptions::image_path is required");
  if (image_name1.empty() || image_name2.empty())
    throw std::invalid_argument("ShowMatchesOptions: a pair of image names is required");
  if (image_name1 == image_name2) throw std::invalid_argument("ShowMatchesOptions: the two images are the same");
  if (max_side < 64) throw std::invalid_argument("ShowMatchesOptions::max_side must be >= 64");
  if (max_lines < 0) throw std::invalid_argument("ShowMatchesOptions::max_lines must be >= 0");
  if (output_path.empty()) throw std::invalid_argument("ShowMatchesOptions::output_path is required");
}

ShowMatchesSummary ShowMatches(const ShowMatchesOptions& o) {
  o.Check();
  if (!std::filesystem::is_regular_file(o.database_path))
    throw std::invalid_argument(o.database_path + ": no such database");
  const Database db = Database::Open(o.database_path, Database::Mode::kReadOnly);
  const Image image1 = RequireImage(db, o.image_name1, o.database_path);
  const Image image2 = RequireImage(db, o.image_name2, o.database_path);
  const Keypoints k1 = db.ReadKeypoints(image1.image_id), k2 = db.ReadKeypoints(image2.image_id);
  const FeatureMatches matches = db.ReadMatches(image1.image_id, image2.image_id);
  const std::optional<TwoViewGeometry> geometry = db.ReadTwoViewGeometry(image1.image_id, image2.image_id);
  for (const FeatureMatch& m : matches) {
    if (m.idx1 >= static_cast<uint32_t>(k1.rows()) || m.idx2 >= static_cast<uint32_t>(k2.rows())) {
      throw std::invalid_argument(o.database_path + ": a match of " + o.image_name1 + " - " + o.image_name2 +
                                  " refers to a keypoint that does not exist");
    }
  }
  const PictureImage p1 = LoadScaled((std::filesystem::path(o.image_path) / o.image_name1).string(), o.max_side);
  const PictureImage p2 = LoadScaled((std::filesystem::path(o.image_path) / o.image_name2).string(), o.max_side);

  ShowMatchesSummary summary;
  summary.num_keypoints1 = k1.rows();
  summary.num_keypoints2 = k2.rows();
  summary.num_matches = static_cast<int>(matches.size());
  std::set<std::pair<uint32_t, uint32_t>> inliers;
  if (geometry) {
    for (const FeatureMatch& m : geometry->inlier_matches) inliers.insert({m.idx1, m.idx2});
    summary.num_inliers = static_cast<int>(inliers.size());
  }
  const int title = 28;
  cv::Mat picture(title + std::max(p1.bgr.rows, p2.bgr.rows), p1.bgr.cols + p2.bgr.cols, CV_8UC3, cv::Scalar(0, 0, 0));
  p1.bgr.copyTo(picture(cv::Rect(0, title, p1.bgr.cols, p1.bgr.rows)));
  p2.bgr.copyTo(picture(cv::Rect(p1.bgr.cols, title, p2.bgr.cols, p2.bgr.rows)));
  cv::Mat body = picture(cv::Rect(0, title, picture.cols, picture.rows - title));
  for (int i = 0; i < k1.rows(); ++i) cv::circle(body, ToPicture(k1, i, p1.scale, 0), 1, kKeypoint, cv::FILLED);
  for (int i = 0; i < k2.rows(); ++i)
    cv::circle(body, ToPicture(k2, i, p2.scale, p1.bgr.cols), 1, kKeypoint, cv::FILLED);
  const size_t stride = o.max_lines == 0 ? 1 : (matches.size() + o.max_lines - 1) / o.max_lines;
  // Outliers first, so that the inliers are drawn over them.
  for (const bool inlier_pass : {false, true}) {
    for (size_t i = 0; i < matches.size(); i += std::max<size_t>(stride, 1)) {
      const FeatureMatch& m = matches[i];
      const bool inlier = inliers.count({m.idx1, m.idx2}) > 0;
      if (inlier != inlier_pass || (o.verified_only && !inlier)) continue;
      cv::line(body, ToPicture(k1, m.idx1, p1.scale, 0), ToPicture(k2, m.idx2, p2.scale, p1.bgr.cols),
               inlier ? kInlier : kOutlier, 1, cv::LINE_AA);
    }
  }
  const std::string text =
      o.image_name1 + " - " + o.image_name2 + ": " + std::to_string(summary.num_matches) + " matches, " +
      (geometry ? std::to_string(summary.num_inliers) + " verified (green)" : std::string("not verified"));
  cv::putText(picture, text, {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  if (!cv::imwrite(o.output_path, picture)) throw std::invalid_argument(o.output_path + ": cannot write the picture");
  summary.width = picture.cols;
  summary.height = picture.rows;
  return summary;
}

}  // namespace superncn
