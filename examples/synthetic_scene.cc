#include "examples/synthetic_scene.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <stdexcept>

namespace superncn {
namespace {

// A textured rectangle: corner + s * u + t * v, s, t in [0, 1].
struct Quad {
  cv::Vec3d corner, u, v;
  int texture;
  double texture_scale;  // texture repeats per unit length
};

cv::Mat MakeTexture(std::mt19937* rng, int size) {
  cv::Mat tex(size, size, CV_8UC3);
  std::uniform_int_distribution<int> c(30, 230), pos(0, size - 1), rad(4, size / 10), kind(0, 2);
  tex.setTo(cv::Scalar(c(*rng), c(*rng), c(*rng)));
  for (int i = 0; i < 260; ++i) {
    const cv::Scalar color(c(*rng), c(*rng), c(*rng));
    const cv::Point p(pos(*rng), pos(*rng));
    switch (kind(*rng)) {
      case 0:
        cv::circle(tex, p, rad(*rng), color, cv::FILLED, cv::LINE_AA);
        break;
      case 1:
        cv::rectangle(tex, p, p + cv::Point(rad(*rng) * 2, rad(*rng)), color, cv::FILLED);
        break;
      default:
        cv::line(tex, p, cv::Point(pos(*rng), pos(*rng)), color, 1 + rad(*rng) / 8, cv::LINE_AA);
        break;
    }
  }
  cv::GaussianBlur(tex, tex, cv::Size(3, 3), 0.7);
  return tex;
}

std::vector<Quad> MakeScene() {
  std::vector<Quad> q;
  // Ground (z = 0) and back wall (y = 5).
  q.push_back({{-7, -7, 0}, {14, 0, 0}, {0, 12, 0}, 0, 0.25});
  q.push_back({{-7, 5, 0}, {14, 0, 0}, {0, 0, 5}, 1, 0.25});
  // Box A: [-1.2, 1.2] x [-1, 1] x [0, 1.6]; box B: [1.8, 2.8] x [1.2, 2.4] x [0, 2.4].
  auto box = [&q](cv::Vec3d lo, cv::Vec3d hi, int tex) {
    const cv::Vec3d d = hi - lo;
    q.push_back({lo, {d[0], 0, 0}, {0, 0, d[2]}, tex, 0.5});                         // front (y = lo)
    q.push_back({{lo[0], hi[1], lo[2]}, {d[0], 0, 0}, {0, 0, d[2]}, tex, 0.5});      // back
    q.push_back({lo, {0, d[1], 0}, {0, 0, d[2]}, tex + 1, 0.5});                     // left
    q.push_back({{hi[0], lo[1], lo[2]}, {0, d[1], 0}, {0, 0, d[2]}, tex + 1, 0.5});  // right
    q.push_back({{lo[0], lo[1], hi[2]}, {d[0], 0, 0}, {0, d[1], 0}, tex + 2, 0.5});  // top
  };
  box({-1.2, -1, 0}, {1.2, 1, 1.6}, 2);
  box({1.8, 1.2, 0}, {2.8, 2.4, 2.4}, 5);
  return q;
}

cv::Vec3f SampleTexture(const cv::Mat& tex, double s, double t) {
  const double x = std::fmod(s * tex.cols, tex.cols), y = std::fmod(t * tex.rows, tex.rows);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = (x0 + 1) % tex.cols, y1 = (y0 + 1) % tex.rows;
  const double ax = x - x0, ay = y - y0;
  cv::Vec3f out;
  for (int c = 0; c < 3; ++c) {
    out[c] = static_cast<float>((1 - ax) * (1 - ay) * tex.at<cv::Vec3b>(y0, x0)[c] +
                                ax * (1 - ay) * tex.at<cv::Vec3b>(y0, x1)[c] +
                                (1 - ax) * ay * tex.at<cv::Vec3b>(y1, x0)[c] + ax * ay * tex.at<cv::Vec3b>(y1, x1)[c]);
  }
  return out;
}

}  // namespace

void SyntheticSceneOptions::Check() const {
  if (num_views < 2) throw std::invalid_argument("SyntheticSceneOptions::num_views must be >= 2");
  if (width < 64 || height < 64) throw std::invalid_argument("SyntheticSceneOptions: image must be >= 64x64");
  if (!(focal > 0)) throw std::invalid_argument("SyntheticSceneOptions::focal must be > 0");
}

std::vector<SyntheticView> RenderSyntheticScene(const SyntheticSceneOptions& o) {
  o.Check();
  std::mt19937 rng(o.seed);
  std::vector<cv::Mat> textures;
  for (int i = 0; i < 8; ++i) textures.push_back(MakeTexture(&rng, 1024));
  const std::vector<Quad> scene = MakeScene();
  const cv::Vec3d target(0.6, 0.8, 0.8);
  constexpr int kSuper = 2;  // supersampling factor against aliasing
  std::vector<SyntheticView> views;
  for (int v = 0; v < o.num_views; ++v) {
    // Cameras on an arc in front of the scene, looking at the target.
    const double angle = (-45.0 + 90.0 * v / (o.num_views - 1)) * M_PI / 180.0;
    const cv::Vec3d center(7.0 * std::sin(angle), -7.0 * std::cos(angle), 2.6 + 0.3 * std::sin(3.0 * angle));
    const cv::Vec3d z = cv::normalize(target - center);
    const cv::Vec3d x = cv::normalize(z.cross(cv::Vec3d(0, 0, 1)));
    const cv::Vec3d y = z.cross(x);
    const cv::Matx33d R(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
    const int W = o.width * kSuper, H = o.height * kSuper;
    const double f = o.focal * kSuper;
    cv::Mat big(H, W, CV_32FC3);
    for (int r = 0; r < H; ++r) {
      for (int c = 0; c < W; ++c) {
        // Ray through the pixel centre (COLMAP's convention: centre at +0.5).
        const cv::Vec3d d_cam((c + 0.5 - W / 2.0) / f, (r + 0.5 - H / 2.0) / f, 1.0);
        const cv::Vec3d d = R.t() * d_cam;
        double best = std::numeric_limits<double>::max();
        cv::Vec3f color(200, 170, 140);  // sky
        color *= static_cast<float>(0.8 + 0.2 * r / H);
        for (const Quad& q : scene) {
          const cv::Vec3d n = q.u.cross(q.v);
          const double denom = n.dot(d);
          if (std::abs(denom) < 1e-12) continue;
          const double t = n.dot(q.corner - center) / denom;
          if (t <= 1e-6 || t >= best) continue;
          const cv::Vec3d p = center + t * d - q.corner;
          const double s = p.dot(q.u) / q.u.dot(q.u), w = p.dot(q.v) / q.v.dot(q.v);
          if (s < 0 || s > 1 || w < 0 || w > 1) continue;
          best = t;
          const double lu = cv::norm(q.u) * q.texture_scale, lv = cv::norm(q.v) * q.texture_scale;
          // Simple shading by the face orientation, so faces differ as in sunlight.
          const double shade = 0.6 + 0.4 * std::abs(cv::normalize(n).dot(cv::normalize(cv::Vec3d(0.4, -0.5, 0.8))));
          color = SampleTexture(textures[q.texture], s * lu, w * lv) * static_cast<float>(shade);
        }
        big.at<cv::Vec3f>(r, c) = color;
      }
    }
    cv::Mat small;
    cv::resize(big, small, cv::Size(o.width, o.height), 0, 0, cv::INTER_AREA);
    const bool night = o.alternate_night && (v % 2 == 1);
    if (night) {
      // Night: gamma darkening, a blue-orange colour cast and sensor noise.
      cv::Mat noise(small.size(), CV_32FC3);
      cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(3.0));
      for (int r = 0; r < small.rows; ++r) {
        for (int c = 0; c < small.cols; ++c) {
          cv::Vec3f& px = small.at<cv::Vec3f>(r, c);
          for (int k = 0; k < 3; ++k) px[k] = 255.0f * std::pow(px[k] / 255.0f, 1.8f) * 0.45f;
          px[0] *= 1.25f;
          px[2] *= 0.85f;
        }
      }
      small += noise;
    }
    SyntheticView view;
    char name[64];
    std::snprintf(name, sizeof(name), "view_%02d_%s.png", v, night ? "night" : "day");
    view.name = name;
    small.convertTo(view.image, CV_8UC3);
    view.K = cv::Matx33d(o.focal, 0, o.width / 2.0, 0, o.focal, o.height / 2.0, 0, 0, 1);
    view.R = R;
    view.t = -(R * center);
    views.push_back(std::move(view));
  }
  return views;
}

std::vector<std::string> WriteSyntheticScene(const std::vector<SyntheticView>& views, const std::string& folder) {
  std::filesystem::create_directories(folder);
  std::vector<std::string> names;
  for (const auto& v : views) {
    const std::string path = (std::filesystem::path(folder) / v.name).string();
    if (!cv::imwrite(path, v.image)) throw std::runtime_error(path + ": cannot write image");
    names.push_back(v.name);
  }
  return names;
}

}  // namespace superncn
