#include "matcher/superncn_model.h"

#include <gtest/gtest.h>

#include <fstream>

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
