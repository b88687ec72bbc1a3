#include "colmap_db/types.h"

#include <algorithm>
#include <stdexcept>

namespace superncn {
namespace {

struct ModelInfo {
  CameraModel model;
  const char* name;
  int num_params;
  int num_focal;  // leading focal parameters
};

constexpr ModelInfo kModels[] = {
    {CameraModel::kSimplePinhole, "SIMPLE_PINHOLE", 3, 1},
    {CameraModel::kPinhole, "PINHOLE", 4, 2},
    {CameraModel::kSimpleRadial, "SIMPLE_RADIAL", 4, 1},
    {CameraModel::kRadial, "RADIAL", 5, 1},
    {CameraModel::kOpenCV, "OPENCV", 8, 2},
    {CameraModel::kOpenCVFisheye, "OPENCV_FISHEYE", 8, 2},
    {CameraModel::kFullOpenCV, "FULL_OPENCV", 12, 2},
    {CameraModel::kFOV, "FOV", 5, 2},
    {CameraModel::kSimpleRadialFisheye, "SIMPLE_RADIAL_FISHEYE", 4, 1},
    {CameraModel::kRadialFisheye, "RADIAL_FISHEYE", 5, 1},
    {CameraModel::kThinPrismFisheye, "THIN_PRISM_FISHEYE", 12, 2},
};

const ModelInfo& Info(CameraModel model) {
  for (const auto& info : kModels) {
    if (info.model == model) return info;
  }
  throw std::invalid_argument("unknown camera model id " + std::to_string(static_cast<int>(model)));
}

}  // namespace

CameraModel CameraModelFromName(const std::string& name) {
  for (const auto& info : kModels) {
    if (name == info.name) return info.model;
  }
  std::string known;
  for (const auto& info : kModels) known += std::string(known.empty() ? "" : ", ") + info.name;
  throw std::invalid_argument("unknown camera model '" + name + "' (known: " + known + ")");
}

std::string CameraModelName(CameraModel model) { return Info(model).name; }

int CameraModelNumParams(CameraModel model) { return Info(model).num_params; }
int CameraModelNumFocalParams(CameraModel model) { return Info(model).num_focal; }

std::vector<double> DefaultCameraParams(CameraModel model, double focal, int width, int height) {
  const ModelInfo& info = Info(model);
  std::vector<double> params(info.num_params, 0.0);
  for (int i = 0; i < info.num_focal; ++i) params[i] = focal;
  params[info.num_focal] = width / 2.0;
  params[info.num_focal + 1] = height / 2.0;
  if (model == CameraModel::kFOV) params[4] = 1e-2;  // COLMAP's FOV default omega
  return params;
}

pair_t ImagePairToPairId(image_t image_id1, image_t image_id2) {
  constexpr pair_t kMaxNumImages = 2147483647;
  if (image_id1 > image_id2) std::swap(image_id1, image_id2);
  return kMaxNumImages * image_id1 + image_id2;
}

std::pair<image_t, image_t> PairIdToImagePair(pair_t pair_id) {
  constexpr pair_t kMaxNumImages = 2147483647;
  const image_t image_id2 = pair_id % kMaxNumImages;
  const image_t image_id1 = (pair_id - image_id2) / kMaxNumImages;
  return {image_id1, image_id2};
}

}  // namespace superncn
