// Plain data types shared by the database layer, the importer and the matcher command.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace superncn {

using camera_t = int64_t;
using image_t = int64_t;
using pair_t = int64_t;

// COLMAP's camera model ids (3.8 knows 0..10).
enum class CameraModel : int {
  kSimplePinhole = 0,
  kPinhole = 1,
  kSimpleRadial = 2,
  kRadial = 3,
  kOpenCV = 4,
  kOpenCVFisheye = 5,
  kFullOpenCV = 6,
  kFOV = 7,
  kSimpleRadialFisheye = 8,
  kRadialFisheye = 9,
  kThinPrismFisheye = 10,
};

// Parses "SIMPLE_RADIAL" etc.; throws std::invalid_argument naming the model for unknown names.
CameraModel CameraModelFromName(const std::string& name);
std::string CameraModelName(CameraModel model);
// Number of parameters of a model (SIMPLE_RADIAL: f, cx, cy, k -> 4).
int CameraModelNumParams(CameraModel model);
// Number of its leading focal-length parameters (the principal point follows them).
int CameraModelNumFocalParams(CameraModel model);
// Default parameters as COLMAP's ImageReader sets them: focal f for every focal slot, principal point at the
// image centre, distortion 0.
std::vector<double> DefaultCameraParams(CameraModel model, double focal, int width, int height);

struct Camera {
  camera_t camera_id = -1;  // -1 until written
  CameraModel model = CameraModel::kSimpleRadial;
  int width = 0;
  int height = 0;
  std::vector<double> params;
  bool prior_focal_length = false;  // true when the focal length is known (EXIF or user), as in COLMAP
};

struct Image {
  image_t image_id = -1;  // -1 until written
  std::string name;       // relative to the image folder, '/' separated
  camera_t camera_id = -1;
};

// Keypoints as COLMAP stores them: float32 rows x cols, cols in {2, 4, 6}; (0,0) is the top-left image corner.
struct Keypoints {
  int cols = 2;
  std::vector<float> data;  // row-major, size rows * cols
  int rows() const { return cols == 0 ? 0 : static_cast<int>(data.size() / cols); }
};

// Descriptors: uint8 (every schema) or float32 (only COLMAP 4.x schemas with descriptors.type).
struct Descriptors {
  int rows = 0;
  int cols = 0;
  bool is_float = false;
  std::vector<uint8_t> data_u8;  // rows * cols when !is_float
  std::vector<float> data_f32;   // rows * cols when is_float
};

// One correspondence: keypoint index in the first and in the second image.
struct FeatureMatch {
  uint32_t idx1 = 0;
  uint32_t idx2 = 0;
  bool operator==(const FeatureMatch& o) const { return idx1 == o.idx1 && idx2 == o.idx2; }
};
using FeatureMatches = std::vector<FeatureMatch>;

// two_view_geometries.config values.
enum class TwoViewConfig : int {
  kUndefined = 0,
  kDegenerate = 1,
  kCalibrated = 2,
  kUncalibrated = 3,
  kPlanar = 4,
  kPanoramic = 5,
  kPlanarOrPanoramic = 6,
  kWatermark = 7,
  kMultiple = 8,
};

struct TwoViewGeometry {
  TwoViewConfig config = TwoViewConfig::kUndefined;
  FeatureMatches inlier_matches;
  std::optional<std::array<double, 9>> F, E, H;
  std::optional<std::array<double, 4>> qvec;  // w, x, y, z
  std::optional<std::array<double, 3>> tvec;
};

// COLMAP's pair id: smaller id first.
pair_t ImagePairToPairId(image_t image_id1, image_t image_id2);
std::pair<image_t, image_t> PairIdToImagePair(pair_t pair_id);
// True when (id1, id2) must be swapped to be stored (id1 > id2).
inline bool SwapImagePair(image_t image_id1, image_t image_id2) { return image_id1 > image_id2; }

}  // namespace superncn
