#include "training/keypoint_distillation.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

#include "matcher/superncn_model.h"
#include "tests/test_support.h"

namespace superncn {
namespace {

// The targets undo the decoder's depth-to-space exactly: a map that one pass of logits gives back is their softmax
// (its 64 pixels and, as the rest of 1, its dustbin).
TEST(AdaptedMapCellTargets, AOnePassMapGivesBackTheSoftmaxOfItsLogits) {
  torch::manual_seed(3);
  const torch::Tensor logits = torch::randn({2, 65, 3, 5}) * 3;
  const torch::Tensor targets = AdaptedMapCellTargets(KeypointLogitsToProbability(logits));
  ASSERT_EQ(targets.sizes(), logits.sizes());
  EXPECT_TRUE(torch::allclose(targets, torch::softmax(logits, 1), 1e-5, 1e-6));
  const DistillationAgreement a = MeasureAgreement(logits, targets);
  EXPECT_DOUBLE_EQ(a.argmax_within_1px, 1.0);
  EXPECT_EQ(a.cells, 2 * 3 * 5 / 4);
  const double entropy = -(targets * targets.clamp_min(1e-30).log()).sum(1).mean().item<double>();
  EXPECT_NEAR(a.cross_entropy, entropy, 1e-5);
}

// An average over warps can put more than 1 in a cell: its dustbin is then 0 and the 64 pixels are renormalised.
TEST(AdaptedMapCellTargets, ACellSummingAboveOneHasNoDustbin) {
  torch::Tensor map = torch::zeros({1, 1, 8, 16});
  map.index_put_({0, 0, 2, 3}, 0.9);
  map.index_put_({0, 0, 5, 6}, 0.6);   // cell 0 sums to 1.5
  map.index_put_({0, 0, 1, 9}, 0.25);  // cell 1: 0.25, dustbin 0.75
  const torch::Tensor t = AdaptedMapCellTargets(map);
  EXPECT_NEAR(t[0][2 * 8 + 3][0][0].item<float>(), 0.6f, 1e-6);
  EXPECT_NEAR(t[0][5 * 8 + 6][0][0].item<float>(), 0.4f, 1e-6);
  EXPECT_NEAR(t[0][64][0][0].item<float>(), 0.0f, 1e-6);
  EXPECT_NEAR(t[0][1 * 8 + 1][0][1].item<float>(), 0.25f, 1e-6);
  EXPECT_NEAR(t[0][64][0][1].item<float>(), 0.75f, 1e-6);
  EXPECT_THROW(AdaptedMapCellTargets(torch::zeros({1, 1, 12, 16})), std::invalid_argument);
}

// Off by one pixel still agrees, off by two does not.
TEST(MeasureAgreement, CountsArgmaxesWithinOnePixel) {
  torch::Tensor targets = torch::zeros({1, 65, 1, 2});
  targets.index_put_({0, 3 * 8 + 3, 0, 0}, 1.0);
  targets.index_put_({0, 3 * 8 + 3, 0, 1}, 1.0);
  torch::Tensor logits = torch::zeros({1, 65, 1, 2});
  logits.index_put_({0, 4 * 8 + 4, 0, 0}, 10.0);  // (4, 4) against (3, 3): within 1 px
  logits.index_put_({0, 3 * 8 + 5, 0, 1}, 10.0);  // (5, 3) against (3, 3): 2 px off
  EXPECT_EQ(MeasureAgreement(logits.slice(3, 0, 1), targets.slice(3, 0, 1)).argmax_within_1px, 1.0);
  EXPECT_EQ(MeasureAgreement(logits.slice(3, 1, 2), targets.slice(3, 1, 2)).argmax_within_1px, 0.0);
}

// Cells outside `valid` neither count in the loss nor in the agreement.
TEST(MeasureAgreement, CountsOnlyTheValidCells) {
  torch::Tensor targets = torch::zeros({1, 65, 1, 2});
  targets.index_put_({0, 3 * 8 + 3, 0, 0}, 0.8);
  targets.index_put_({0, 64, 0, 0}, 0.2);
  targets.index_put_({0, 3 * 8 + 3, 0, 1}, 1.0);  // the strongest cell
  torch::Tensor logits = torch::zeros({1, 65, 1, 2});
  logits.index_put_({0, 3 * 8 + 3, 0, 0}, 10.0);  // right
  logits.index_put_({0, 0, 0, 1}, 10.0);          // wrong
  torch::Tensor valid = torch::ones({1, 1, 1, 2});
  EXPECT_EQ(MeasureAgreement(logits, targets, valid).argmax_within_1px, 0.0);  // the strongest quarter: cell 1
  valid.index_put_({0, 0, 0, 1}, 0.0);
  const DistillationAgreement only_first = MeasureAgreement(logits, targets, valid);
  EXPECT_EQ(only_first.argmax_within_1px, 1.0);
  EXPECT_NEAR(only_first.cross_entropy,
              SoftCellCrossEntropy(logits.slice(3, 0, 1), targets.slice(3, 0, 1)).item<double>(), 1e-6);
  EXPECT_THROW(SoftCellCrossEntropy(logits, targets, torch::ones({1, 1, 2, 2})), std::invalid_argument);
}

// The identity fills every cell but the margin's; a shift leaves the cells it uncovers out.
TEST(WarpedValidCells, LeavesOutTheBorderAWarpUncovers) {
  const torch::Tensor identity = WarpedValidCells(cv::Matx33d::eye(), 64, 32, /*margin=*/8);
  ASSERT_EQ(identity.sizes(), (std::vector<int64_t>{1, 1, 4, 8}));
  EXPECT_EQ(identity.sum().item<float>(), 2 * 6);  // the inner 2 x 6 cells
  EXPECT_EQ(WarpedValidCells(cv::Matx33d::eye(), 64, 32, 0).sum().item<float>(), 32);
  const cv::Matx33d right(1, 0, 16, 0, 1, 0, 0, 0, 1);  // content moves 16 px right: the first 2 columns are black
  const torch::Tensor shifted = WarpedValidCells(right, 64, 32, 0);
  EXPECT_EQ(shifted.sum().item<float>(), 4 * 6);
  EXPECT_EQ(shifted.slice(3, 0, 2).sum().item<float>(), 0);
  EXPECT_THROW(WarpedValidCells(right, 60, 32, 0), std::invalid_argument);
}

// A webcam's maps take the mean of its counted maps, by the weight; photos and a camera without counted maps keep
// their own.
TEST(BlendWithCameraMeans, BlendsEachWebcamMapWithItsFolderMeanOfTheCountedMaps) {
  const auto constant = [](float v) { return cv::Mat(2, 3, CV_32F, cv::Scalar(v)); };
  const std::vector<cv::Mat> maps = {constant(1), constant(2), constant(4), constant(8), constant(16), constant(32)};
  const std::vector<int> cameras = {0, 0, 0, -1, 1, 2};
  const std::vector<bool> counts = {false, true, true, true, true, false};  // image 0 and camera 2 held out
  const std::vector<cv::Mat> mean = BlendWithCameraMeans(maps, cameras, counts, 1);
  const std::vector<float> expected_mean = {3, 3, 3, 8, 16, 32};
  const std::vector<cv::Mat> half = BlendWithCameraMeans(maps, cameras, counts, 0.5);
  const std::vector<float> expected_half = {2, 2.5, 3.5, 8, 16, 32};
  for (size_t i = 0; i < maps.size(); ++i) {
    EXPECT_FLOAT_EQ(mean[i].at<float>(1, 2), expected_mean[i]) << i;
    EXPECT_FLOAT_EQ(half[i].at<float>(0, 0), expected_half[i]) << i;
  }
  EXPECT_FLOAT_EQ(maps[0].at<float>(0, 0), 1);  // the input is left alone
  EXPECT_THROW(BlendWithCameraMeans(maps, cameras, counts, 1.5), std::invalid_argument);
  EXPECT_THROW(BlendWithCameraMeans(maps, {0, 0}, counts, 1), std::invalid_argument);
  std::vector<cv::Mat> mixed = maps;
  mixed[1] = cv::Mat(3, 3, CV_32F, cv::Scalar(2));
  EXPECT_THROW(BlendWithCameraMeans(mixed, cameras, counts, 1), std::invalid_argument);
}

TEST(KeypointDistillationOptions, CheckNamesTheField) {
  KeypointDistillationOptions o;
  o.data.photo_dirs = {"photos"};
  o.teacher_model = "t.pt";
  o.output_model = "o.pt";
  o.run_dir = "run";
  EXPECT_NO_THROW(o.Check());
  o.width = 100;
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { o.Check(); }).find("width"), std::string::npos);
  o.width = 96;
  o.teacher_warps = 0;
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { o.Check(); }).find("teacher_warps"), std::string::npos);
  o.teacher_warps = 8;
  o.warped_copies = -1;
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { o.Check(); }).find("warped_copies"), std::string::npos);
  o.warped_copies = 0;
  o.webcam_mean_weight = 1.5;
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { o.Check(); }).find("webcam_mean_weight"), std::string::npos);
  o.webcam_mean_weight = 1;
  o.student_init = "branch.pt";
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { o.Check(); }).find("student_init"), std::string::npos);
  o.student = DistillationStudent::kConv3;
  EXPECT_NO_THROW(o.Check());
}

// The parameters of `before`'s keypoint decoder that differ in `after`; every other parameter of `before` is expected
// bit for bit in `after` (which may have more: a keypoint branch).
int KeypointDecoderTensorsChanged(const SuperNCNModel& before, const SuperNCNModel& after) {
  const auto after_parameters = after->named_parameters();
  int changed = 0, others = 0;
  for (const auto& p : before->named_parameters()) {
    const bool equal = torch::equal(p.value(), after_parameters[p.key()]);
    if (p.key().find("keypoint_decoder.") != std::string::npos) {
      changed += !equal;
    } else {
      EXPECT_TRUE(equal) << p.key();
      ++others;
    }
  }
  EXPECT_GT(others, 0);
  return changed;
}

// A small distillation of a random teacher (BatchNorm, torch seed `seed`, saved in dir as teacher.pt) on `photos`.
KeypointDistillationOptions SmallDistillation(const std::string& photos, const testing::TempDir& dir, int seed) {
  ModelArchitecture architecture;
  architecture.features.batch_norm = true;
  torch::manual_seed(seed);
  SuperNCNModel teacher(architecture);
  teacher->eval();
  SaveCheckpoint(dir.File("teacher.pt"), teacher, {}, /*trained=*/false);
  KeypointDistillationOptions o;
  o.data.photo_dirs = {photos};
  o.teacher_model = dir.File("teacher.pt");
  o.run_dir = dir.File("run");
  o.teacher_warps = 2;
  o.width = 128;
  o.height = 96;
  o.holdout_fraction = 0.25;
  o.batch = 4;
  o.learning_rate = 3e-3;
  return o;
}

// On real photos: the written model is the teacher with its keypoint decoder changed, every other tensor (the
// encoder, its BatchNorm statistics, the descriptor decoder, NC) bit for bit, and the decoder learnt the training
// images' targets (the held-out cross-entropy falls).
TEST(DistillKeypointDecoder, ChangesTheKeypointDecoderAloneAndItLearnsTheAdaptedMap) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  SUPERNCN_REQUIRE_SHARED_DATA(webcam, "train/webcam/chamonix");
  testing::TempDir dir;
  KeypointDistillationOptions o = SmallDistillation(photos, dir, /*seed=*/0);
  o.data.webcam_dirs = {webcam};  // the webcam images learn their folder's mean map
  o.webcam_mean_weight = 1;
  o.max_images = 30;
  o.output_model = dir.File("distilled.pt");
  o.steps = 150;
  o.warped_copies = 1;
  const KeypointDistillationResult r = DistillKeypointDecoder(o, "test");
  EXPECT_GT(r.train_images, 0);
  EXPECT_GT(r.holdout_images, 0);
  EXPECT_LT(r.after.cross_entropy, r.before.cross_entropy);
  EXPECT_GT(r.after_warped.cells, 0);
  EXPECT_LT(r.after_warped.cross_entropy, r.before_warped.cross_entropy);
  EXPECT_TRUE(std::filesystem::exists(dir.File("run/distill_log.csv")));
  const LoadedModel distilled = LoadCheckpoint(o.output_model);
  const LoadedModel original = LoadCheckpoint(o.teacher_model);
  EXPECT_GT(KeypointDecoderTensorsChanged(original.model, distilled.model), 0);
  const auto buffers_before = original.model->named_buffers(), buffers_after = distilled.model->named_buffers();
  for (const auto& b : buffers_before) EXPECT_TRUE(torch::equal(b.value(), buffers_after[b.key()])) << b.key();
}

// The conv3 student writes the teacher with a keypoint branch: the descriptors, the encoder and NC bit for bit the
// teacher's, the branch the student's conv3 block (moved off the teacher's), and the map it gives learnt the target.
TEST(DistillKeypointDecoder, AConv3StudentWritesTheTeacherWithAKeypointBranch) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  testing::TempDir dir;
  KeypointDistillationOptions o = SmallDistillation(photos, dir, /*seed=*/1);
  o.output_model = dir.File("branch.pt");
  o.student = DistillationStudent::kConv3;
  o.steps = 100;
  const KeypointDistillationResult r = DistillKeypointDecoder(o, "test");
  EXPECT_LT(r.after.cross_entropy, r.before.cross_entropy);
  LoadedModel branch = LoadCheckpoint(o.output_model);
  ASSERT_TRUE(branch.model->architecture().features.keypoint_branch);
  LoadedModel original = LoadCheckpoint(o.teacher_model);
  EXPECT_GT(KeypointDecoderTensorsChanged(original.model, branch.model), 0);
  const auto before = original.model->named_parameters(), after = branch.model->named_parameters();
  EXPECT_FALSE(torch::equal(after["features.keypoint_branch.conv3b.weight"], before["features.encoder.conv3b.weight"]));
  branch.model->eval();
  original.model->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor image = torch::rand({1, 1, 96, 128});
  const FeatureNetworkOutput a = original.model->features->forward(image), b = branch.model->features->forward(image);
  EXPECT_TRUE(torch::equal(a.descriptors, b.descriptors));
  EXPECT_TRUE(torch::equal(a.features_8, b.features_8));
  EXPECT_FALSE(torch::equal(a.keypoint_logits, b.keypoint_logits));
  EXPECT_TRUE(torch::allclose(b.keypoint_logits, branch.model->features->keypoint_logits(image)));
  EXPECT_THROW(ParseDistillationStudent("encoder"), std::invalid_argument);

  // Going on from the branch starts where it ended; a model without a branch is refused naming its file.
  KeypointDistillationOptions more = o;
  more.student_init = o.output_model;
  more.output_model = dir.File("branch_more.pt");
  more.steps = 20;
  const KeypointDistillationResult r_more = DistillKeypointDecoder(more, "test");
  EXPECT_NEAR(r_more.before.cross_entropy, r.after.cross_entropy, 1e-4);
  more.student_init = o.teacher_model;
  EXPECT_NE(testing::ErrorOf<CheckpointError>([&] { DistillKeypointDecoder(more, "test"); }).find("teacher.pt"),
            std::string::npos);
}

}  // namespace
}  // namespace superncn
