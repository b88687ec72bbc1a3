// The mapper's fallback with the real colmap binary on real images: when COLMAP keeps no model of min_model_size,
// ColmapRunner::Map maps again keeping smaller ones (a partial model rather than none).
#include <gtest/gtest.h>

#include <filesystem>

#include "colmap_db/colmap_runner.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

namespace fs = std::filesystem;

TEST(MapperEndToEnd, KeepsAPartialModelWhenNoneReachesMinModelSize) {
  // Two places COLMAP's SIFT reconstructs fully at 640 px (the evaluation): each forms its own model, so no model
  // holds all the images (COLMAP only counts images that have verified matches).
  const std::string castle = testing::SharedDataPath("sfm/openmvg_sceaux_castle/images");
  const std::string fountain = testing::SharedDataPath("eval/strecha/fountain-P11/images");
  if (castle.empty() || fountain.empty()) {
    if (testing::RunningInCI())
      FAIL() << "CI=true but ../shared/data (sfm/openmvg_sceaux_castle, eval/strecha) is missing";
    GTEST_SKIP() << "../shared/data is absent: skipping";
  }
  testing::TempDir dir;
  testing::CopyImages(castle, dir.File("images/castle"), 3);
  testing::CopyImages(fountain, dir.File("images/fountain"), 3);
  const ColmapRunner colmap;
  const std::string db = dir.File("db.db");
  colmap.ExtractSift(db, dir.File("images"), 2, 640);
  colmap.MatchSift(db, ImagePairing::kExhaustive, "", 0, 2);
  MapperOptions strict;
  strict.min_model_size = 20;  // COLMAP keeps a model only if it holds min(20, 6) = all 6 images
  strict.fallback_min_model_size = 0;
  strict.num_threads = 2;
  EXPECT_THROW(colmap.Map(db, dir.File("images"), dir.File("strict"), strict), std::runtime_error);
  MapperOptions with_fallback = strict;
  with_fallback.fallback_min_model_size = 3;
  const ReconstructionSummary s = colmap.Map(db, dir.File("images"), dir.File("fallback"), with_fallback);
  EXPECT_EQ(s.num_registered_images, 3);  // one whole place
  EXPECT_GT(s.num_points, 50);
  // The option is checked: a fallback that is not below min_model_size makes no sense.
  MapperOptions bad;
  bad.fallback_min_model_size = bad.min_model_size;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
