// Localisation end to end: a model of five strecha castle-P30 views (superncn_colmap_match --reconstruct, the shipped
// model at 640 px), then the next view registered into it (--register_into: matching against the model's images,
// COLMAP's image_registrator and bundle_adjuster), with the real colmap binary. castle-P30 is training data; the test
// checks the workflow, not the model's quality.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "colmap_db/colmap_runner.h"
#include "colmap_db/database.h"
#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

const std::vector<std::string> kModelViews = {"0000.jpg", "0005.jpg", "0006.jpg", "0007.jpg", "0008.jpg"};
const std::string kQuery = "0009.jpg";

int RegisteredImages(const std::string& output) {
  std::smatch m;
  if (!std::regex_search(output, m, std::regex(R"(registered images:\s+(\d+) / \d+)"))) return -1;
  return std::stoi(m[1]);
}

TEST(Localisation, RegistersANewViewIntoAModelAndLeavesTheModelAndOldRowsAsTheyWere) {
  SUPERNCN_REQUIRE_SHARED_DATA(images, "train/multiview/strecha_castle-P30/images");
  testing::TempDir dir;
  const std::string db = dir.File("db.db"), binary = testing::BinaryDir() + "/colmap_plugin/superncn_colmap_match";
  {
    std::ofstream model(dir.File("model.txt")), all(dir.File("all.txt")), pairs(dir.File("pairs.txt"));
    for (const auto& name : kModelViews) {
      model << name << "\n";
      all << name << "\n";
      pairs << kQuery << " " << name << "\n";
    }
    all << kQuery << "\n";
  }
  const ProcessResult mapped =
      RunProcess({binary, "--database_path", db, "--image_path", images, "--image_list_path", dir.File("model.txt"),
                  "--max_image_size", "640", "--reconstruct", "--output_path", dir.File("sparse")});
  ASSERT_EQ(mapped.exit_code, 0) << mapped.Tail(30);
  ASSERT_EQ(RegisteredImages(mapped.output), 5) << mapped.Tail(30);
  const std::string model = dir.File("sparse/0");
  const std::string model_images = testing::ReadFileBytes(model + "/images.bin");
  std::vector<Keypoints> old_keypoints;
  {
    const Database database = Database::Open(db, Database::Mode::kReadOnly);
    for (const auto& image : database.ReadAllImages()) old_keypoints.push_back(database.ReadKeypoints(image.image_id));
  }

  const std::vector<std::string> localise = {binary,
                                             "--database_path",
                                             db,
                                             "--image_path",
                                             images,
                                             "--image_list_path",
                                             dir.File("all.txt"),
                                             "--pairs_path",
                                             dir.File("pairs.txt"),
                                             "--max_image_size",
                                             "640",
                                             "--register_into",
                                             model,
                                             "--output_path",
                                             dir.File("localised")};
  const ProcessResult r = RunProcess(localise);
  ASSERT_EQ(r.exit_code, 0) << r.Tail(30);
  EXPECT_EQ(RegisteredImages(r.output), 6) << r.Tail(30);
  EXPECT_NE(r.output.find("keypoints written:    1 images (5 already in the database, unchanged)"), std::string::npos)
      << r.output;
  // The query is in the new model; the input model and the rows written before are unchanged.
  ColmapRunner().ExportModelText(dir.File("localised"), dir.File("localised_text"));
  EXPECT_NE(testing::ReadFileBytes(dir.File("localised_text/images.txt")).find(kQuery), std::string::npos);
  EXPECT_EQ(testing::ReadFileBytes(model + "/images.bin"), model_images);
  {
    const Database database = Database::Open(db, Database::Mode::kReadOnly);
    const std::vector<Image> all = database.ReadAllImages();
    ASSERT_EQ(all.size(), 6u);
    for (size_t i = 0; i < old_keypoints.size(); ++i) {
      EXPECT_EQ(database.ReadKeypoints(all[i].image_id).data, old_keypoints[i].data) << all[i].name;
    }
  }
  // Bad localisation input is refused before the first write.
  const std::string before = testing::ReadFileBytes(db);
  auto same_folder = localise;
  same_folder.back() = model;
  const ProcessResult refused = RunProcess(same_folder);
  EXPECT_NE(refused.exit_code, 0);
  EXPECT_NE(refused.output.find("--output_path must differ from --register_into"), std::string::npos) << refused.output;
  auto not_a_model = localise;
  not_a_model[not_a_model.size() - 3] = images;
  const ProcessResult refused2 = RunProcess(not_a_model);
  EXPECT_NE(refused2.output.find("--register_into is not a COLMAP model"), std::string::npos) << refused2.output;
  // An existing model at --output_path, a folder inside the input model, a file, a truncated model, a model of
  // another database: each refused naming it, before the first write (issue 36).
  std::filesystem::copy(model, dir.File("truncated"));
  std::filesystem::resize_file(dir.File("truncated/images.bin"), std::filesystem::file_size(model + "/images.bin") - 9);
  { std::ofstream(dir.File("a_file")) << "x"; }
  auto with = [&](int from_end, const std::string& value) {
    auto args = localise;
    args[args.size() - from_end] = value;
    return args;
  };
  auto another_database = localise;
  another_database[2] = dir.File("another.db");
  another_database.back() = dir.File("out_another");
  auto truncated = with(3, dir.File("truncated"));
  truncated.back() = dir.File("out_truncated");
  const std::vector<std::pair<std::vector<std::string>, std::string>> bad = {
      {localise, "already holds a model"},
      {with(1, model + "/inside"), "lies inside the input model"},
      {with(1, dir.File("a_file")), "--output_path is a file"},
      {truncated, "truncated/images.bin: truncated"},
      {another_database, "--register_into needs a model of this database"}};
  for (const auto& [args, expected] : bad) {
    const ProcessResult r = RunProcess(args);
    EXPECT_NE(r.exit_code, 0) << expected;
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << ": " << r.Tail(5);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.File("another.db")));
  EXPECT_FALSE(std::filesystem::exists(model + "/inside"));
  EXPECT_EQ(testing::ReadFileBytes(db), before);
}

}  // namespace
}  // namespace superncn
