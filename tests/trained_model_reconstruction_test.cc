// The shipped model's reconstruction acceptance test (issue 4), in the default suite:
// superncn_colmap_match --reconstruct --max_image_size 640 on sfm/hloc_sacre_coeur registers >= 8 of 10 images with
// a mean reprojection error < 2 px and a mean track length > 2.5. Needs the trained weights; fails on a model (or a
// pipeline) that does not match well. COLMAP verifies and maps on one thread (--colmap_threads 1, the default), so
// the numbers are the same from run to run; with more threads they were not (10 or 3 images registered).
#include <gtest/gtest.h>

#include <iostream>
#include <regex>

#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

TEST(TrainedModel, ReconstructsSacreCoeurAt640Pixels) {
  SUPERNCN_REQUIRE_SHARED_DATA(images, "sfm/hloc_sacre_coeur/images");
  testing::TempDir dir;
  const ProcessResult r = RunProcess({testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match", "--database_path",
                                      dir.File("db.db"), "--image_path", images, "--output_path", dir.File("sparse"),
                                      "--reconstruct", "--max_image_size", "640"});
  ASSERT_EQ(r.exit_code, 0) << r.Tail(30);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(registered images:\s+(\d+) / (\d+))"))) << r.Tail(30);
  EXPECT_EQ(std::stoi(m[2]), 10);
  EXPECT_GE(std::stoi(m[1]), 8);
  const std::string registered = m[1];
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(mean track length:\s+([0-9.]+))"))) << r.Tail(30);
  EXPECT_GT(std::stod(m[1]), 2.5);
  const std::string track = m[1];
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex(R"(mean reproj. error:\s+([0-9.]+))"))) << r.Tail(30);
  EXPECT_LT(std::stod(m[1]), 2.0);
  // The numbers behind the verdict, for the log (the model card quotes them).
  std::cout << "sacre_coeur at 640 px: " << registered << " / 10 registered, mean track length " << track
            << ", mean reprojection error " << m[1] << " px\n";
}

}  // namespace
}  // namespace superncn
