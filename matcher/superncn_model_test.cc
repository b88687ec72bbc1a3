#include "matcher/superncn_model.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>

#include "tests/test_support.h"

namespace superncn {
namespace {

std::string ErrorOf(const std::string& path) {
  try {
    LoadCheckpoint(path);
  } catch (const CheckpointError& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, RoundTripsWeightsAndProvenance) {
  testing::TempDir dir;
  torch::manual_seed(2);
  SuperNCNModel model(ModelArchitecture{});
  SaveCheckpoint(dir.File("m.pt"), model, {"superncn_train ...", "train/photos", "abc123", "notes"}, true);
  const LoadedModel loaded = LoadCheckpoint(dir.File("m.pt"));
  EXPECT_TRUE(loaded.trained);
  EXPECT_EQ(loaded.provenance.commit, "abc123");
  const auto p1 = model->named_parameters(), p2 = loaded.model->named_parameters();
  ASSERT_EQ(p1.size(), p2.size());
  for (const auto& item : p1) EXPECT_TRUE(torch::equal(item.value(), p2[item.key()])) << item.key();
}

// A BatchNorm model keeps its running statistics (buffers) through a save and load; a checkpoint whose metadata has
// no "batch_norm" (every one before v7) loads as a network without BatchNorm.
TEST(Checkpoint, RoundTripsBatchNormStatisticsAndReadsOldMetadata) {
  testing::TempDir dir;
  torch::manual_seed(4);
  ModelArchitecture arch;
  arch.features.batch_norm = true;
  SuperNCNModel model(arch);
  model->features->train();
  model->features->forward(torch::rand({2, 1, 32, 32}));  // moves the running statistics off their initial values
  SaveCheckpoint(dir.File("bn.pt"), model, {}, true);
  const LoadedModel loaded = LoadCheckpoint(dir.File("bn.pt"));
  EXPECT_TRUE(loaded.model->architecture().features.batch_norm);
  const auto b1 = model->named_buffers(), b2 = loaded.model->named_buffers();
  ASSERT_EQ(b1.size(), b2.size());
  ASSERT_GT(b1.size(), 0u);
  for (const auto& item : b1) EXPECT_TRUE(torch::equal(item.value(), b2[item.key()])) << item.key();
  EXPECT_FALSE(torch::equal(b2["features.encoder.bn1a.running_mean"], torch::zeros({32})));

  // The same file with its statistics removed: the error names the missing buffer.
  torch::serialize::InputArchive in;
  in.load_from(dir.File("bn.pt"));
  c10::IValue meta;
  in.read("metadata", meta);
  torch::serialize::OutputArchive no_stats;
  no_stats.write("metadata", meta);
  for (const auto& item : model->named_parameters()) no_stats.write(item.key(), item.value());
  no_stats.save_to(dir.File("no_stats.pt"));
  const std::string err = ErrorOf(dir.File("no_stats.pt"));
  EXPECT_NE(err.find("missing tensor 'features.encoder.bn1a.running_mean'"), std::string::npos) << err;

  // Old metadata (no "batch_norm" key) with the weights of a plain network.
  SuperNCNModel plain(ModelArchitecture{});
  nlohmann::json old_meta = nlohmann::json::parse(meta.toStringRef());
  old_meta["architecture"].erase("batch_norm");
  torch::serialize::OutputArchive old;
  old.write("metadata", c10::IValue(old_meta.dump()));
  for (const auto& item : plain->named_parameters()) old.write(item.key(), item.value());
  old.save_to(dir.File("old.pt"));
  EXPECT_FALSE(LoadCheckpoint(dir.File("old.pt")).model->architecture().features.batch_norm);
}

// A keypoint branch is in the metadata and its tensors load back; a network without one writes no such key.
TEST(Checkpoint, RoundTripsAKeypointBranch) {
  testing::TempDir dir;
  torch::manual_seed(6);
  ModelArchitecture arch;
  arch.features.batch_norm = true;
  arch.features.keypoint_branch = true;
  SuperNCNModel model(arch);
  SaveCheckpoint(dir.File("branch.pt"), model, {}, true);
  const LoadedModel loaded = LoadCheckpoint(dir.File("branch.pt"));
  EXPECT_TRUE(loaded.model->architecture().features.keypoint_branch);
  const auto p1 = model->named_parameters(), p2 = loaded.model->named_parameters();
  ASSERT_EQ(p1.size(), p2.size());
  EXPECT_TRUE(torch::equal(p1["features.keypoint_branch.conv3a.weight"], p2["features.keypoint_branch.conv3a.weight"]));
  SuperNCNModel plain(ModelArchitecture{});
  SaveCheckpoint(dir.File("plain.pt"), plain, {}, true);
  torch::serialize::InputArchive archive;
  archive.load_from(dir.File("plain.pt"));
  c10::IValue meta;
  ASSERT_TRUE(archive.try_read("metadata", meta));
  EXPECT_FALSE(nlohmann::json::parse(meta.toStringRef()).at("architecture").contains("keypoint_branch"));
}

TEST(Checkpoint, SaysWhatIsWrong) {
  testing::TempDir dir;
  EXPECT_NE(ErrorOf(dir.File("missing.pt")).find("does not exist"), std::string::npos);
  std::ofstream(dir.File("garbage.pt")) << "not a checkpoint";
  EXPECT_NE(ErrorOf(dir.File("garbage.pt")).find("not a SuperNCN checkpoint"), std::string::npos);
  // Weights of another architecture under this architecture's metadata: a shape error naming the tensor.
  ModelArchitecture wide;
  wide.features.stem_channels = 16;
  SuperNCNModel model(wide);
  torch::serialize::OutputArchive archive;
  ModelArchitecture normal;
  SuperNCNModel reference(normal);
  SaveCheckpoint(dir.File("ref.pt"), reference, {}, true);
  torch::serialize::InputArchive in;
  in.load_from(dir.File("ref.pt"));
  c10::IValue meta;
  in.read("metadata", meta);
  archive.write("metadata", meta);
  for (const auto& item : model->named_parameters()) archive.write(item.key(), item.value());
  archive.save_to(dir.File("wrong.pt"));
  const std::string err = ErrorOf(dir.File("wrong.pt"));
  EXPECT_NE(err.find("features.encoder.conv1a.weight"), std::string::npos) << err;
  EXPECT_NE(err.find("has shape"), std::string::npos) << err;
}

}  // namespace
}  // namespace superncn
