#include "bench/pose_eval.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <sstream>
#include <stdexcept>

#include "bench/correspondence_eval.h"
#include "bench/data_lines.h"
#include "bench/homography_eval.h"
#include "colmap_db/image_reader.h"
#include "formats/strecha_cameras.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A world -> camera pose (x_cam = R X + t) of one image.
struct WorldToCamera {
  PoseView view;
  cv::Matx33d R;
  cv::Vec3d t;
};

PosePair Relative(const std::string& set, const WorldToCamera& a, const WorldToCamera& b) {
  PosePair p;
  p.set = set;
  p.view0 = a.view;
  p.view1 = b.view;
  p.R = b.R * a.R.t();
  p.t = b.t - p.R * a.t;
  return p;
}

std::vector<double> ReadNumbers(std::istream& in, size_t n, const std::string& where) {
  std::vector<double> v(n);
  for (auto& x : v) {
    if (!(in >> x)) throw std::runtime_error(where + ": expected " + std::to_string(n) + " numbers");
  }
  return v;
}

cv::Matx33d Mat33(const std::vector<double>& v, size_t offset) {
  cv::Matx33d m;
  for (int i = 0; i < 9; ++i) m.val[i] = v.at(offset + i);
  return m;
}

std::ifstream OpenOrThrow(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  return in;
}

// Normalised camera coordinates of pixel-centre points, undistorting SIMPLE_RADIAL by fixed-point iteration.
std::vector<cv::Point2d> Normalise(const std::vector<cv::Point2d>& pts, const PoseView& v) {
  std::vector<cv::Point2d> out;
  out.reserve(pts.size());
  const double fx = v.K(0, 0), fy = v.K(1, 1), cx = v.K(0, 2), cy = v.K(1, 2);
  for (const auto& p : pts) {
    const double xd = (p.x - cx) / fx, yd = (p.y - cy) / fy;
    double x = xd, y = yd;
    for (int it = 0; it < 20 && v.radial_k1 != 0; ++it) {
      const double f = 1 + v.radial_k1 * (x * x + y * y);
      x = xd / f;
      y = yd / f;
    }
    out.emplace_back(x, y);
  }
  return out;
}

// One strecha camera (training/dataset.h reads the files) in OpenCV types.
struct StrechaCamera {
  std::string name;
  cv::Matx33d K, camera_to_world;
  cv::Vec3d centre;
};

std::vector<StrechaCamera> ReadStrechaCameras(const std::string& scene_dir, const std::string& cameras_folder,
                                              const std::string& images_folder = "images") {
  std::vector<StrechaCamera> cams;
  for (const auto& [path, pose] : ReadStrechaScene(scene_dir, cameras_folder, images_folder)) {
    StrechaCamera c;
    c.name = fs::path(path).filename().string();
    for (int i = 0; i < 9; ++i) {
      c.K.val[i] = pose.K[i];
      c.camera_to_world.val[i] = pose.camera_to_world[i];
    }
    c.centre = cv::Vec3d(pose.centre[0], pose.centre[1], pose.centre[2]);
    cams.push_back(c);
  }
  return cams;
}

// Every unordered pair (i < j) of the cameras.
std::vector<PosePair> AllPairs(const std::string& set_name, const std::vector<WorldToCamera>& cams) {
  std::vector<PosePair> pairs;
  for (size_t i = 0; i < cams.size(); ++i) {
    for (size_t j = i + 1; j < cams.size(); ++j) pairs.push_back(Relative(set_name, cams[i], cams[j]));
  }
  return pairs;
}

}  // namespace

std::vector<PosePair> LoadStrechaPairs(const std::string& scene_dir, const std::string& set_name,
                                       const std::string& cameras_folder, const std::string& images_folder) {
  std::vector<WorldToCamera> cams;
  for (const StrechaCamera& s : ReadStrechaCameras(scene_dir, cameras_folder, images_folder)) {
    WorldToCamera c;
    c.view.path = (fs::path(scene_dir) / images_folder / s.name).string();
    c.view.K = s.K;
    c.R = s.camera_to_world.t();
    c.t = -(c.R * s.centre);
    cams.push_back(c);
  }
  if (cams.size() < 2) throw std::runtime_error(scene_dir + ": fewer than 2 images with cameras");
  return AllPairs(set_name, cams);
}

std::map<std::string, cv::Vec3d> LoadStrechaCentres(const std::string& scene_dir, const std::string& cameras_folder) {
  std::map<std::string, cv::Vec3d> centres;
  for (const StrechaCamera& s : ReadStrechaCameras(scene_dir, cameras_folder)) centres[s.name] = s.centre;
  return centres;
}

std::vector<PosePair> LoadMiddleburyPairs(const std::string& dir, const std::string& set_name) {
  std::string par;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename().string().size() > 8 &&
        e.path().string().rfind("_par.txt") == e.path().string().size() - 8) {
      par = e.path().string();
    }
  }
  if (par.empty()) throw std::runtime_error(dir + ": no *_par.txt camera file");
  std::ifstream in = OpenOrThrow(par);
  int n = 0;
  if (!(in >> n) || n < 2) throw std::runtime_error(par + ": bad image count");
  std::vector<WorldToCamera> cams(n);
  for (auto& c : cams) {
    std::string name;
    if (!(in >> name)) throw std::runtime_error(par + ": fewer images than its count");
    const auto v = ReadNumbers(in, 21, par + " (" + name + ")");
    c.view.path = (fs::path(dir) / name).string();
    c.view.K = Mat33(v, 0);
    c.R = Mat33(v, 9);
    c.t = cv::Vec3d(v[18], v[19], v[20]);
  }
  std::vector<PosePair> pairs;
  for (int i = 0; i < n; ++i) pairs.push_back(Relative(set_name, cams[i], cams[(i + 1) % n]));
  return pairs;
}

std::vector<PosePair> LoadSuperGluePairs(const std::string& pairs_file, const std::string& image_dir,
                                         const std::string& set_name) {
  std::vector<PosePair> pairs;
  ForEachDataLine(pairs_file, [&](std::istringstream& ss, const std::string& where) {
    std::string n0, n1;
    ss >> n0 >> n1;
    const auto v = ReadNumbers(ss, 2 + 9 + 9 + 16, where);
    if (v[0] != 0 || v[1] != 0) throw std::runtime_error(where + ": rotated images (rot0/rot1 != 0) are not supported");
    PosePair p;
    p.set = set_name;
    p.view0.path = (fs::path(image_dir) / n0).string();
    p.view1.path = (fs::path(image_dir) / n1).string();
    p.view0.K = Mat33(v, 2);
    p.view1.K = Mat33(v, 11);
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) p.R(r, c) = v[20 + 4 * r + c];
      p.t[r] = v[20 + 4 * r + 3];
    }
    pairs.push_back(p);
  });
  if (pairs.empty()) throw std::runtime_error(pairs_file + ": no pairs");
  return pairs;
}

std::vector<PosePair> LoadColmapPosePairs(const std::string& poses_file, const std::string& image_dir,
                                          const std::string& set_name) {
  std::vector<WorldToCamera> cams;
  ForEachDataLine(poses_file, [&](std::istringstream& ss, const std::string& where) {
    std::string name, model;
    ss >> name >> model;
    if (model != "SIMPLE_RADIAL") throw std::runtime_error(where + ": only SIMPLE_RADIAL cameras are supported");
    const auto v = ReadNumbers(ss, 13, where);  // W H f cx cy k qw qx qy qz tx ty tz
    WorldToCamera c;
    c.view.path = (fs::path(image_dir) / name).string();
    // COLMAP's principal point is in the corner convention; -0.5 gives the pixel-centre one.
    c.view.K = cv::Matx33d(v[2], 0, v[3] - 0.5, 0, v[2], v[4] - 0.5, 0, 0, 1);
    c.view.radial_k1 = v[5];
    const double w = v[6], x = v[7], y = v[8], z = v[9];
    c.R = cv::Matx33d(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), 2 * (x * y + z * w),
                      1 - 2 * (x * x + z * z), 2 * (y * z - x * w), 2 * (x * z - y * w), 2 * (y * z + x * w),
                      1 - 2 * (x * x + y * y));
    c.t = cv::Vec3d(v[10], v[11], v[12]);
    cams.push_back(c);
  });
  if (cams.size() < 2) throw std::runtime_error(poses_file + ": fewer than 2 images");
  return AllPairs(set_name, cams);
}

void RelativePoseErrors(const cv::Matx33d& R_gt, const cv::Vec3d& t_gt, const cv::Matx33d& R_est,
                        const cv::Vec3d& t_est, double* rotation_deg, double* translation) {
  const double c = std::clamp((cv::trace(R_gt.t() * R_est) - 1) / 2, -1.0, 1.0);
  *rotation_deg = std::acos(c) * 180.0 / CV_PI;
  const double n_gt = cv::norm(t_gt), n_est = cv::norm(t_est);
  *translation = (n_gt == 0 || n_est == 0) ? kInf : cv::norm(t_est * (n_gt / n_est) - t_gt) / n_gt;
}

PoseError EstimatePoseError(const PosePair& pair, const std::vector<cv::Point2d>& points0,
                            const std::vector<cv::Point2d>& points1, double ransac_threshold_px, double scale) {
  if (points0.size() != points1.size()) throw std::invalid_argument("EstimatePoseError: point lists differ in length");
  PoseError e;
  e.num_matches = static_cast<int>(points0.size());
  e.rotation_deg = e.translation = kInf;
  if (points0.size() < 5) return e;
  const auto n0 = Normalise(points0, pair.view0), n1 = Normalise(points1, pair.view1);
  const double focal = (pair.view0.K(0, 0) + pair.view0.K(1, 1) + pair.view1.K(0, 0) + pair.view1.K(1, 1)) / 4 * scale;
  cv::Mat mask;
  const cv::Mat E =
      cv::findEssentialMat(n0, n1, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, 0.9999, ransac_threshold_px / focal, mask);
  if (E.rows < 3 || E.cols != 3) return e;
  cv::Mat R, t;
  // findEssentialMat may return several stacked solutions; recoverPose's cheirality test picks the pose of the first.
  e.num_inliers = cv::recoverPose(E.rowRange(0, 3), n0, n1, cv::Mat::eye(3, 3, CV_64F), R, t, mask);
  if (e.num_inliers < 5) return e;
  RelativePoseErrors(pair.R, pair.t, cv::Matx33d(R), cv::Vec3d(t), &e.rotation_deg, &e.translation);
  return e;
}

PoseMetrics SummarisePose(const std::vector<PoseError>& errors) {
  PoseMetrics m;
  m.num_pairs = static_cast<int>(errors.size());
  m.rotation_success.assign(kRotationThresholds.size(), 0);
  m.translation_success.assign(kTranslationThresholds.size(), 0);
  for (const auto& e : errors) {
    for (size_t k = 0; k < kRotationThresholds.size(); ++k)
      m.rotation_success[k] += e.rotation_deg < kRotationThresholds[k];
    for (size_t k = 0; k < kTranslationThresholds.size(); ++k) {
      m.translation_success[k] += e.translation < kTranslationThresholds[k];
    }
    m.mean_matches += e.num_matches;
    m.mean_inliers += e.num_inliers;
  }
  if (m.num_pairs > 0) {
    for (auto& v : m.rotation_success) v /= m.num_pairs;
    for (auto& v : m.translation_success) v /= m.num_pairs;
    m.mean_matches /= m.num_pairs;
    m.mean_inliers /= m.num_pairs;
  }
  return m;
}

std::vector<double> EpipolarDistances(const PosePair& pair, const std::vector<cv::Point2d>& points0,
                                      const std::vector<cv::Point2d>& points1) {
  if (points0.size() != points1.size()) throw std::invalid_argument("EpipolarDistances: point lists differ in length");
  const cv::Vec3d& t = pair.t;
  const cv::Matx33d t_cross(0, -t[2], t[1], t[2], 0, -t[0], -t[1], t[0], 0);
  const cv::Matx33d F = pair.view1.K.inv().t() * t_cross * pair.R * pair.view0.K.inv();
  return SymmetricEpipolarDistances(F, points0, points1);
}

std::vector<PosePairResult> RunPosePairs(const std::vector<PosePair>& pairs, const std::string& set_id,
                                         int max_image_size, double ransac_px, EvalMethod* method) {
  ScaledViewCache views(max_image_size);
  std::vector<ViewPair> view_pairs;
  for (const auto& p : pairs) view_pairs.emplace_back(&views.Load(p.view0.path).view, &views.Load(p.view1.path).view);
  method->Prepare(set_id, view_pairs);
  std::vector<PosePairResult> results;
  for (const PosePair& p : pairs) {
    const ScaledView& v0 = views.Load(p.view0.path);
    const ScaledView& v1 = views.Load(p.view1.path);
    std::vector<cv::Point2f> pa, pb;
    method->Match(v0.view, v1.view, &pa, &pb);
    // K's frame: the pixel-centre convention at the original size.
    const std::vector<cv::Point2d> q0 = ScaledViewCache::ToStoredPixelCentres(v0, pa);
    const std::vector<cv::Point2d> q1 = ScaledViewCache::ToStoredPixelCentres(v1, pb);
    const double scale = (v0.sx + v0.sy + v1.sx + v1.sy) / 4;
    PosePairResult r;
    r.error = EstimatePoseError(p, q0, q1, ransac_px, scale);
    r.epipolar_px = EpipolarDistances(p, q0, q1);
    for (double& d : r.epipolar_px) d *= scale;
    results.push_back(std::move(r));
  }
  return results;
}

}  // namespace superncn
