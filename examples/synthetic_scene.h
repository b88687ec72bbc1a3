// A non-planar textured synthetic scene (ground, two boxes, a back wall) rendered by ray casting from cameras on an
// arc, in a "day" and a darkened, noisy, colour-cast "night" variant. The example's own data: no download needed.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace superncn {

struct SyntheticSceneOptions {
  // Number of cameras on the arc.
  int num_views = 10;
  // Image size in pixels.
  int width = 640;
  int height = 480;
  // Focal length in pixels.
  double focal = 520.0;
  // Views with an odd index are rendered as "night" when true.
  bool alternate_night = true;
  // Seed of the textures and the sensor noise.
  unsigned seed = 7;

  void Check() const;
};

struct SyntheticView {
  std::string name;  // file name, e.g. "view_03_night.png"
  cv::Mat image;     // 8-bit BGR
  cv::Matx33d K;     // intrinsics (pixel centres at integer coordinates + 0.5: COLMAP's convention)
  cv::Matx33d R;     // world -> camera rotation
  cv::Vec3d t;       // world -> camera translation
};

// Renders every view. Deterministic for a seed.
std::vector<SyntheticView> RenderSyntheticScene(const SyntheticSceneOptions& options);

// Writes the views as PNG files into `folder` (created) and returns their names.
std::vector<std::string> WriteSyntheticScene(const std::vector<SyntheticView>& views, const std::string& folder);

}  // namespace superncn
