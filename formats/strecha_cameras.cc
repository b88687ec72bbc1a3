#include "formats/strecha_cameras.h"

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>

#include "formats/import_data.h"
#include "util/image_files.h"

namespace superncn {
namespace fs = std::filesystem;

std::vector<std::pair<std::string, StrechaCameraPose>> ReadStrechaScene(const std::string& scene_dir,
                                                                        const std::string& cameras_folder,
                                                                        const std::string& images_folder) {
  std::vector<std::pair<std::string, StrechaCameraPose>> views;
  for (const auto& name : ListImageNames((fs::path(scene_dir) / images_folder).string())) {
    const std::string path = (fs::path(scene_dir) / cameras_folder / (name + ".camera")).string();
    std::ifstream in(path);
    if (!in) throw InputFileError(path + ": cannot open the camera of image " + name);
    std::array<double, 26> v{};
    for (double& x : v) {
      if (!(in >> x)) throw InputFileError(path + ": expected 26 numbers (K, 3 zeros, R, C, w h)");
    }
    StrechaCameraPose c;
    std::copy(v.begin(), v.begin() + 9, c.K.begin());
    std::copy(v.begin() + 12, v.begin() + 21, c.camera_to_world.begin());
    std::copy(v.begin() + 21, v.begin() + 24, c.centre.begin());
    views.emplace_back((fs::path(scene_dir) / images_folder / name).string(), c);
  }
  if (views.size() < 2) throw InputFileError(scene_dir + ": a multi-view scene needs at least 2 images with cameras");
  return views;
}

}  // namespace superncn
