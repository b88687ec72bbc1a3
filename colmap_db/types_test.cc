#include "colmap_db/types.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace superncn {
namespace {

TEST(Types, CameraModelNamesRoundTripWithColmapsParameterCounts) {
  // COLMAP 3.8's models: id, name, parameters.
  const std::vector<std::tuple<int, std::string, int>> models = {{0, "SIMPLE_PINHOLE", 3},
                                                                 {1, "PINHOLE", 4},
                                                                 {2, "SIMPLE_RADIAL", 4},
                                                                 {3, "RADIAL", 5},
                                                                 {4, "OPENCV", 8},
                                                                 {5, "OPENCV_FISHEYE", 8},
                                                                 {6, "FULL_OPENCV", 12},
                                                                 {7, "FOV", 5},
                                                                 {8, "SIMPLE_RADIAL_FISHEYE", 4},
                                                                 {9, "RADIAL_FISHEYE", 5},
                                                                 {10, "THIN_PRISM_FISHEYE", 12}};
  for (const auto& [id, name, params] : models) {
    const CameraModel model = CameraModelFromName(name);
    EXPECT_EQ(static_cast<int>(model), id) << name;
    EXPECT_EQ(CameraModelName(model), name);
    EXPECT_EQ(CameraModelNumParams(model), params) << name;
  }
  try {
    CameraModelFromName("SIMPLE_RADIAL_X");
    FAIL() << "an unknown model was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("SIMPLE_RADIAL_X"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("THIN_PRISM_FISHEYE"), std::string::npos) << e.what();
  }
  EXPECT_THROW(CameraModelName(static_cast<CameraModel>(11)), std::invalid_argument);
}

TEST(Types, DefaultParametersAsColmapsImageReader) {
  EXPECT_EQ(DefaultCameraParams(CameraModel::kSimpleRadial, 768, 640, 480), (std::vector<double>{768, 320, 240, 0}));
  EXPECT_EQ(DefaultCameraParams(CameraModel::kPinhole, 500, 101, 50), (std::vector<double>{500, 500, 50.5, 25}));
  EXPECT_EQ(DefaultCameraParams(CameraModel::kOpenCV, 10, 4, 2), (std::vector<double>{10, 10, 2, 1, 0, 0, 0, 0}));
  EXPECT_EQ(DefaultCameraParams(CameraModel::kFOV, 10, 4, 2), (std::vector<double>{10, 10, 2, 1, 1e-2}));
}

TEST(Types, PairIdsFollowColmap) {
  // COLMAP: pair_id = 2147483647 * min(id1, id2) + max(id1, id2).
  EXPECT_EQ(ImagePairToPairId(1, 2), 2147483649);
  EXPECT_EQ(ImagePairToPairId(2, 1), 2147483649);
  EXPECT_EQ(ImagePairToPairId(7, 300000), 7 * 2147483647LL + 300000);
  for (const auto& [a, b] : std::vector<std::pair<image_t, image_t>>{{1, 2}, {5, 3}, {1000000, 2147483646}}) {
    const auto [first, second] = PairIdToImagePair(ImagePairToPairId(a, b));
    EXPECT_EQ(first, std::min(a, b));
    EXPECT_EQ(second, std::max(a, b));
  }
  EXPECT_TRUE(SwapImagePair(3, 2));
  EXPECT_FALSE(SwapImagePair(2, 3));
}

}  // namespace
}  // namespace superncn
