// The mapper's fallback with the real colmap binary on real images: when COLMAP keeps no model of min_model_size,
// ColmapRunner::Map maps again keeping smaller ones (a partial model rather than none).
#include <gtest/gtest.h>

#include <filesystem>

#include "colmap_plugin/colmap_runner.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

namespace fs = std::filesystem;

TEST(MapperEndToEnd, KeepsAPartialModelWhenNoneReachesMinModelSize) {
  const std::string sacre = testing::SharedDataPath("sfm/hloc_sacre_coeur/images");
  const std::string photos = testing::SharedDataPath("train/photos/sr_benchmarks/Set14");
  if (sacre.empty() || photos.empty()) {
    if (testing::RunningInCI()) FAIL() << "CI=true but ../shared/data (sfm/hloc_sacre_coeur, train/photos) is missing";
    GTEST_SKIP() << "../shared/data is absent: skipping";
  }
  testing::TempDir dir;
  // 6 views of one place and one unrelated photo, which can never register: no model holds all 7 images.
  testing::CopyImages(sacre, dir.File("images"), 6);
  fs::copy_file(photos + "/img_001.jpg", dir.File("images/zz_unrelated.jpg"));
  const ColmapRunner colmap;
  const std::string db = dir.File("db.db");
  colmap.ExtractSift(db, dir.File("images"), 2, 640);
  colmap.MatchSift(db, "exhaustive", "", 0, 2);
  MapperOptions strict;
  strict.min_model_size = 20;  // COLMAP keeps a model only if it holds min(20, 7) = all 7 images
  strict.fallback_min_model_size = 0;
  strict.num_threads = 2;
  EXPECT_THROW(colmap.Map(db, dir.File("images"), dir.File("strict"), strict), std::runtime_error);
  MapperOptions with_fallback = strict;
  with_fallback.fallback_min_model_size = 3;
  const ReconstructionSummary s = colmap.Map(db, dir.File("images"), dir.File("fallback"), with_fallback);
  EXPECT_GE(s.num_registered_images, 3);
  EXPECT_LE(s.num_registered_images, 6);
  EXPECT_GT(s.num_points, 50);
  // The option is checked: a fallback that is not below min_model_size makes no sense.
  MapperOptions bad;
  bad.fallback_min_model_size = bad.min_model_size;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
