// The libtorch-only training path: tensor warps and distortions against their OpenCV versions, the packed set on
// real training images, and stage 1 on it (finite, decreasing losses; checkpoints that the CPU build loads).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "examples/synthetic_conditions.h"
#include "matcher/superncn_model.h"
#include "tests/test_support.h"
#include "training/dataset.h"
#include "training/packed_set.h"
#include "training/stage1.h"
#include "training/tensor_augment.h"
#include "util/image_files.h"

namespace superncn {
namespace {

namespace fs = std::filesystem;

// The training data this test reads (real images), or "" (skip; a failure under CI).
std::string TrainData() {
  const std::string train = testing::SharedDataPath("train");
  if (train.empty() && testing::RunningInCI()) ADD_FAILURE() << "CI=true but ../shared/data/train is missing";
  return train;
}

// The first `n` images of a folder copied into dest (a small real training set).
void CopyFirst(const std::string& from, const std::string& dest, int n) { testing::CopyImages(from, dest, n); }

torch::Tensor ToTensorGray(const cv::Mat& gray8) {
  cv::Mat f;
  gray8.convertTo(f, CV_32F, 1.0 / 255);
  return torch::from_blob(f.data, {f.rows, f.cols}, torch::kFloat).clone();
}

TEST(TensorAugment, WarpMatchesOpenCvsWarpPerspectiveOnARealImage) {
  const std::string train = TrainData();
  if (train.empty()) GTEST_SKIP() << "../shared/data/train is absent";
  cv::Mat gray;
  cv::cvtColor(LoadCentreCrop(train + "/webcam/chamonix/" + ListImageNames(train + "/webcam/chamonix")[0], 320, 240),
               gray, cv::COLOR_BGR2GRAY);
  std::mt19937 rng(4);
  const Homography H = RandomHomography(&rng, 320, 240, HomographyOptions{});
  cv::Mat expected, expected_valid;
  cv::warpPerspective(gray, expected, ToMatx(H), gray.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::warpPerspective(cv::Mat(gray.size(), CV_32F, cv::Scalar(1)), expected_valid, ToMatx(H), gray.size(),
                      cv::INTER_NEAREST);
  torch::Tensor valid;
  const auto warped = WarpImage(ToTensorGray(gray), H, &valid);
  const auto want = ToTensorGray(expected);
  const auto want_valid = torch::from_blob(expected_valid.data, {240, 320}, torch::kFloat).clone();
  // The valid masks agree except on a sliver along the border; inside, the images agree to quantisation.
  EXPECT_LT((valid != want_valid).to(torch::kFloat).mean().item<double>(), 0.01);
  const auto inner = (valid * want_valid) > 0;
  const double mean_error = (warped - want).abs().masked_select(inner).mean().item<double>();
  EXPECT_LT(mean_error, 2.0 / 255) << "mean |tensor - OpenCV| inside";
  EXPECT_GT(inner.to(torch::kFloat).mean().item<double>(), 0.5);
  EXPECT_THROW(WarpImage(torch::zeros({1, 2, 3}), H, nullptr), std::invalid_argument);
}

TEST(TensorAugment, DistortionsAreSeededAndDoWhatTheySay) {
  torch::manual_seed(0);
  const auto image = torch::rand({48, 64}) * 0.6 + 0.2;
  std::mt19937 a(9), b(9);
  EXPECT_TRUE(torch::equal(PhotometricDistortionGray(image, &a), PhotometricDistortionGray(image, &b)));
  torch::rand({3});  // torch's global generator moving must not change a seeded draw
  EXPECT_TRUE(
      torch::equal(SyntheticDomainGray(image, Domain::kNight, &a), SyntheticDomainGray(image, Domain::kNight, &b)));
  std::mt19937 rng(3);
  const auto night = SyntheticDomainGray(image, Domain::kNight, &rng);
  const auto fog = SyntheticDomainGray(image, Domain::kFog, &rng);
  const auto snow = SyntheticDomainGray(image, Domain::kSnow, &rng);
  EXPECT_LT(night.median().item<double>(), 0.5 * image.median().item<double>());  // glare aside, darker
  EXPECT_LT(fog.std().item<double>(), 0.8 * image.std().item<double>());          // contrast lost
  EXPECT_GT(snow.mean().item<double>(), image.mean().item<double>());             // lifted
  EXPECT_TRUE(torch::equal(SyntheticDomainGray(image, Domain::kDay, &rng), image));
  for (const auto& t : {night, fog, snow}) {
    EXPECT_GE(t.min().item<double>(), 0.0);
    EXPECT_LE(t.max().item<double>(), 1.0);
  }
}

class PackedSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    train_ = TrainData();
    if (train_.empty()) GTEST_SKIP() << "../shared/data/train is absent";
    CopyFirst(train_ + "/photos/sr_benchmarks/Set14", dir_.File("photos"), 6);
    CopyFirst(train_ + "/webcam/chamonix", dir_.File("webcam/chamonix"), 4);
    options_.photo_dirs = {dir_.File("photos")};
    options_.webcam_dirs = {dir_.File("webcam/chamonix")};
    options_.validation_fraction = 0.2;  // 1 of 6 held out
    options_.adaptation_warps = 2;
  }
  // A tiny stage-1 run on the pack: 96x64 crops, 2 pairs a step, stem 8, lr 1e-3, in dir_/run.
  Stage1Options SmallRun(int steps) {
    Stage1Options o;
    o.data.crop_width = 96;
    o.data.crop_height = 64;
    o.steps = steps;
    o.batch_pairs = 2;
    o.learning_rate = 1e-3;
    o.stem_channels = 8;
    o.run_dir = dir_.File("run");
    return o;
  }
  testing::TempDir dir_;
  std::string train_;
  DatasetOptions options_;
};

TEST_F(PackedSetTest, PacksTheTrainingSplitAndRoundTrips) {
  const PackedTrainingSet set = PackTrainingSet(options_, 160, 120, 80);
  ASSERT_EQ(set.size(), 5 + 4);  // the held-out photo is not packed
  EXPECT_EQ(set.images.sizes(), (std::vector<int64_t>{9, 120, 160}));
  EXPECT_EQ((set.cameras < 0).sum().item<int64_t>(), 5);
  EXPECT_GT(set.num_keypoints.min().item<int64_t>(), 10);  // real images have corners
  EXPECT_LE(set.num_keypoints.max().item<int64_t>(), 80);
  SavePackedTrainingSet(set, dir_.File("pack.pt"));
  const PackedTrainingSet back = LoadPackedTrainingSet(dir_.File("pack.pt"));
  EXPECT_TRUE(torch::equal(back.images, set.images));
  EXPECT_TRUE(torch::equal(back.keypoints, set.keypoints));
  EXPECT_TRUE(torch::equal(back.domains, set.domains));
  EXPECT_EQ(back.description, set.description);
  // A file that is not a pack is refused, naming the file.
  std::ofstream(dir_.File("bad.pt")) << "not an archive";
  try {
    LoadPackedTrainingSet(dir_.File("bad.pt"));
    FAIL() << "expected an error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.pt"), std::string::npos) << e.what();
  }
}

TEST_F(PackedSetTest, SamplerDrawsConsistentPairs) {
  DatasetOptions crop = options_;
  crop.crop_width = 128;
  crop.crop_height = 96;
  PackedSampler sampler(PackTrainingSet(options_, 160, 120, 80), crop);
  std::mt19937 rng(2), again(2);
  const Stage1Batch batch = sampler.Sample(6, &rng);
  batch.Check(96, 128);
  EXPECT_TRUE(torch::equal(batch.images, sampler.Sample(6, &again).images));  // seeded
  for (int i = 0; i < batch.pairs(); ++i) {
    // A's keypoints lie in the crop, and H sends most of them onto valid B pixels.
    const auto& k = batch.keypoints_a[i];
    ASSERT_FALSE(k.empty());
    int on_valid = 0;
    for (size_t j = 0; j < k.size(); j += 2) {
      EXPECT_TRUE(k[j] >= 0 && k[j] <= 127 && k[j + 1] >= 0 && k[j + 1] <= 95);
      double x, y;
      ASSERT_TRUE(ApplyHomography(batch.homographies[i], k[j], k[j + 1], &x, &y));
      const int xi = static_cast<int>(std::lround(x)), yi = static_cast<int>(std::lround(y));
      if (xi >= 0 && yi >= 0 && xi < 128 && yi < 96) on_valid += batch.valid_b[i][yi][xi].item<float>() > 0.5f;
    }
    EXPECT_GT(on_valid, static_cast<int>(k.size() / 2) / 3);
  }
  EXPECT_THROW(PackedSampler(PackTrainingSet(options_, 100, 80, 10), crop), std::invalid_argument);  // crop too big
}

TEST_F(PackedSetTest, Stage1OnThePackLearnsAndItsCheckpointsLoadInTheCpuBuild) {
  SavePackedTrainingSet(PackTrainingSet(options_, 112, 80, 60), dir_.File("pack.pt"));
  Stage1Options o = SmallRun(30);
  o.checkpoint_every = 1000;       // only the timed and final saves
  o.checkpoint_every_seconds = 1;  // the GPU script's per-minute save, faster
  o.domain_steps = 1;
  o.domain_replay_size = 12;  // the adversary draws from the last 3 steps' 12 images
  o.domain_replay_batch = 8;
  const PackedSampler sampler(LoadPackedTrainingSet(dir_.File("pack.pt")), o.data);
  const auto draw = [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); };
  EXPECT_EQ(RunStage1(o, draw), 30);
  const std::vector<double> losses = testing::ReadLossColumn(dir_.File("run/log.csv"));
  ASSERT_EQ(losses.size(), 30u);
  for (double l : losses) EXPECT_TRUE(std::isfinite(l));
  double first = 0, last = 0;
  for (int i = 0; i < 6; ++i) first += losses[i], last += losses[24 + i];
  EXPECT_LT(last, first);
  // The weights load as a SuperNCN checkpoint (what the CPU build does with a GPU run's files) and the run resumes
  // from its split Adam state, here stopped by the time limit.
  const LoadedModel m = LoadCheckpoint(dir_.File("run/stage1.pt"));
  EXPECT_EQ(m.model->architecture().features.stem_channels, 8);
  o.steps = 1000;
  o.max_seconds = 0.5;
  const int reached = RunStage1(o, draw);
  EXPECT_GT(reached, 30);
  EXPECT_LT(reached, 1000);
  EXPECT_EQ(ReadRunState(dir_.File("run/state.json")).at("step").get<int>(), reached);
}

// v7's first phase: with both descriptor weights 0 only the detector trains: the descriptor losses are not computed
// (their log columns read 0, the loss is the detector's) and the descriptor decoder does not move, the keypoint
// decoder does.
TEST_F(PackedSetTest, DetectorOnlyPhaseTrainsTheDetectorAlone) {
  SavePackedTrainingSet(PackTrainingSet(options_, 112, 80, 60), dir_.File("pack.pt"));
  Stage1Options o = SmallRun(2);
  o.detector_weight = 1;  // the loss is then the detector's alone (phase A of scripts/train.sh)
  o.descriptor_weight = 0;
  o.fine_descriptor_weight = 0;
  o.domain_adaptation = false;
  const PackedSampler sampler(LoadPackedTrainingSet(dir_.File("pack.pt")), o.data);
  const auto draw = [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); };
  RunStage1(o, draw);
  const auto before = LoadCheckpoint(dir_.File("run/stage1.pt")).model->named_parameters();
  o.steps = 4;
  RunStage1(o, draw);
  const auto after = LoadCheckpoint(dir_.File("run/stage1.pt")).model->named_parameters();
  EXPECT_TRUE(torch::equal(before["features.descriptor_decoder.conv_b.weight"],
                           after["features.descriptor_decoder.conv_b.weight"]));
  EXPECT_FALSE(torch::equal(before["features.keypoint_decoder.conv_b.weight"],
                            after["features.keypoint_decoder.conv_b.weight"]));
  std::ifstream csv(dir_.File("run/log.csv"));
  std::string line;
  std::getline(csv, line);
  ASSERT_EQ(line.rfind("step,loss,detector,descriptor16,descriptor8", 0), 0u) << line;
  int rows = 0;
  while (std::getline(csv, line)) {
    std::stringstream fields(line);
    std::vector<double> v;
    for (std::string f; std::getline(fields, f, ',');) v.push_back(std::stod(f));
    ASSERT_GE(v.size(), 5u);
    EXPECT_GT(v[2], 0) << line;
    EXPECT_DOUBLE_EQ(v[1], v[2]) << line;
    EXPECT_EQ(v[3], 0) << line;
    EXPECT_EQ(v[4], 0) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 4);
}

// A fine-tune of a model file (init_model): the new run starts from its feature network and, with frozen BatchNorm,
// keeps its statistics; an init_model of another architecture is refused, naming the file.
TEST_F(PackedSetTest, InitModelStartsANewRunFromAModelFile) {
  SavePackedTrainingSet(PackTrainingSet(options_, 112, 80, 60), dir_.File("pack.pt"));
  const PackedSampler sampler(LoadPackedTrainingSet(dir_.File("pack.pt")), SmallRun(1).data);
  const auto draw = [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); };
  Stage1Options o = SmallRun(3);
  o.batch_norm = true;
  RunStage1(o, draw);
  const auto init = LoadCheckpoint(dir_.File("run/stage1.pt")).model;
  Stage1Options fine = SmallRun(2);
  fine.batch_norm = true;
  fine.freeze_batch_norm = true;  // allowed at step 0: the init model's statistics are trained
  fine.descriptor_weight = fine.fine_descriptor_weight = 0;  // the descriptor decoder then stays as loaded
  fine.domain_adaptation = false;
  fine.init_model = dir_.File("run/stage1.pt");
  fine.run_dir = dir_.File("fine");
  EXPECT_EQ(RunStage1(fine, draw), 2);
  const auto tuned = LoadCheckpoint(dir_.File("fine/stage1.pt")).model;
  auto init_params = init->named_parameters(), tuned_params = tuned->named_parameters();
  EXPECT_TRUE(torch::equal(init_params["features.descriptor_decoder.conv_b.weight"],
                           tuned_params["features.descriptor_decoder.conv_b.weight"]));
  EXPECT_FALSE(torch::equal(init_params["features.keypoint_decoder.conv_b.weight"],
                            tuned_params["features.keypoint_decoder.conv_b.weight"]));
  auto init_buffers = init->named_buffers(), tuned_buffers = tuned->named_buffers();
  int statistics = 0;
  for (const auto& b : init_buffers) {
    if (b.key().find("running_mean") == std::string::npos) continue;
    EXPECT_TRUE(torch::equal(b.value(), tuned_buffers[b.key()])) << b.key();
    ++statistics;
  }
  EXPECT_GT(statistics, 0);
  Stage1Options other = fine;
  other.run_dir = dir_.File("other");
  other.stem_channels = 16;
  try {
    RunStage1(other, draw);
    ADD_FAILURE() << "an init_model of another stem width was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("run/stage1.pt: init_model has stem_channels 8"), std::string::npos)
        << e.what();
  }
}

// A self-labelling round: the model's own adapted keypoint map labels a pack (teacher_model), and the keypoint decoder
// alone trains on it over the frozen encoder: every other weight and every encoder statistic stays bit for bit, so
// the descriptors do; the detector moves. Asked without a trained encoder, with a loss that would need the encoder,
// or resumed the other way, the run is refused before it writes.
TEST_F(PackedSetTest, KeypointDecoderAloneTrainsOnTheModelsOwnLabels) {
  Stage1Options o = SmallRun(3);
  o.batch_norm = true;
  SavePackedTrainingSet(PackTrainingSet(options_, 112, 80, 60), dir_.File("pack.pt"));
  const PackedSampler shi_tomasi(LoadPackedTrainingSet(dir_.File("pack.pt")), o.data);
  RunStage1(o, [&shi_tomasi](int pairs, std::mt19937* rng) { return shi_tomasi.Sample(pairs, rng); });
  DatasetOptions self_labelled = options_;
  self_labelled.teacher_model = dir_.File("run/stage1.pt");
  const PackedTrainingSet labelled = PackTrainingSet(self_labelled, 112, 80, 60);
  const PackedTrainingSet original = LoadPackedTrainingSet(dir_.File("pack.pt"));
  EXPECT_TRUE(torch::equal(labelled.images, original.images));
  EXPECT_FALSE(torch::equal(labelled.keypoints, original.keypoints));  // other labels, from the model
  EXPECT_GT(labelled.num_keypoints.min().item<int64_t>(), 0);
  const PackedSampler sampler(labelled, o.data);
  const auto draw = [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); };

  Stage1Options head = SmallRun(3);
  head.batch_norm = true;
  head.descriptor_weight = head.fine_descriptor_weight = 0;
  head.domain_adaptation = false;
  head.train_keypoint_decoder_only = true;
  head.run_dir = dir_.File("head");
  head.init_model = "";
  EXPECT_THROW(RunStage1(head, draw), std::invalid_argument);  // no trained encoder
  EXPECT_FALSE(fs::exists(dir_.File("head")));
  head.init_model = dir_.File("run/stage1.pt");
  Stage1Options with_descriptors = head;
  with_descriptors.descriptor_weight = 1;
  EXPECT_THROW(with_descriptors.Check(), std::invalid_argument);
  EXPECT_EQ(RunStage1(head, draw), 3);
  SuperNCNModel init = LoadCheckpoint(dir_.File("run/stage1.pt")).model;
  SuperNCNModel tuned = LoadCheckpoint(dir_.File("head/stage1.pt")).model;
  int decoder_tensors = 0, frozen_tensors = 0;
  const auto tuned_params = tuned->named_parameters();
  for (const auto& p : init->named_parameters()) {
    if (p.key().rfind("features.keypoint_decoder.", 0) == 0) {
      decoder_tensors += !torch::equal(p.value(), tuned_params[p.key()]);
    } else {
      EXPECT_TRUE(torch::equal(p.value(), tuned_params[p.key()])) << p.key();
      ++frozen_tensors;
    }
  }
  EXPECT_GT(decoder_tensors, 0);
  EXPECT_GT(frozen_tensors, 10);
  const auto tuned_buffers = tuned->named_buffers();
  for (const auto& b : init->named_buffers()) {
    if (b.key().rfind("features.encoder.", 0) == 0) {
      EXPECT_TRUE(torch::equal(b.value(), tuned_buffers[b.key()])) << b.key();
    }
  }
  init->eval();
  tuned->eval();
  const auto image = torch::rand({1, 1, 64, 96});
  EXPECT_TRUE(torch::equal(init->features->forward(image).descriptors, tuned->features->forward(image).descriptors));
  // Resuming the decoder-only run as a whole-network run is refused, naming its state.
  Stage1Options whole = head;
  whole.train_keypoint_decoder_only = false;
  whole.steps = 4;
  try {
    RunStage1(whole, draw);
    ADD_FAILURE() << "a decoder-only run resumed as a whole-network run";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("head/state.json"), std::string::npos) << e.what();
  }
}

// The full-size model's files stay under what a GPU session brings back (16 MB each).
TEST(PackedTraining, FullSizeCheckpointFilesAreEachUnder16MB) {
  testing::TempDir dir;
  PackedTrainingSet set;
  set.images = (torch::rand({2, 64, 64}) * 255).to(torch::kUInt8);
  set.keypoints = torch::full({2, 4, 2}, 10, torch::kInt16);
  set.num_keypoints = torch::full({2}, 4, torch::kLong);
  set.domains = torch::zeros({2}, torch::kLong);
  set.cameras = torch::full({2}, -1, torch::kLong);
  Stage1Options o;
  o.data.crop_width = 64;
  o.data.crop_height = 64;
  o.steps = 1;
  o.batch_pairs = 1;
  o.run_dir = dir.File("run");
  const PackedSampler sampler(set, o.data);
  RunStage1(o, [&sampler](int pairs, std::mt19937* rng) { return sampler.Sample(pairs, rng); });
  for (const std::string name :
       {"stage1.pt", "stage1_adam_a.pt", "stage1_adam_b.pt", "domain_classifier.pt", "domain_optimizer.pt"}) {
    ASSERT_TRUE(fs::exists(dir.File("run/" + name))) << name;
    EXPECT_LT(fs::file_size(dir.File("run/" + name)), 16u * 1000 * 1000) << name;
  }
  EXPECT_GT(fs::file_size(dir.File("run/stage1_adam_a.pt")), 4u * 1000 * 1000);  // really the full model
}

}  // namespace
}  // namespace superncn
