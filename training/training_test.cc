#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>

#include "examples/synthetic_conditions.h"
#include "matcher/keypoint_map.h"
#include "tests/test_support.h"
#include "training/dataset.h"
#include "training/losses.h"
#include "training/trainer.h"

namespace superncn {
namespace {

void WriteTexturedImages(const std::string& dir, int n, int w, int h) {
  std::filesystem::create_directories(dir);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> c(0, 255), x(0, w - 1), y(0, h - 1), r(3, 12);
  for (int i = 0; i < n; ++i) {
    cv::Mat img(h, w, CV_8UC3, cv::Scalar(c(rng), c(rng), c(rng)));
    for (int k = 0; k < 60; ++k) {
      cv::rectangle(img, cv::Rect(x(rng), y(rng), r(rng) * 2, r(rng)), cv::Scalar(c(rng), c(rng), c(rng)), cv::FILLED);
    }
    cv::imwrite(dir + "/img_" + std::to_string(i) + ".png", img);
  }
}

TEST(Augment, HomographyAndDomainsFromCaptureTimes) {
  std::mt19937 rng(1);
  const Homography H = RandomHomography(&rng, 320, 240, HomographyOptions{});
  EXPECT_NEAR(H[8], 1.0, 1e-12);
  EXPECT_GT(cv::determinant(ToMatx(H)), 0.2);
  // Inverse and the 4-point fit agree with OpenCV.
  const cv::Matx33d inv = ToMatx(Inverse(H)), cv_inv = ToMatx(H).inv();
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(inv.val[i], cv_inv.val[i], 1e-9 * (1 + std::abs(cv_inv.val[i])));
  const std::array<double, 8> from{0, 0, 320, 0, 320, 240, 0, 240}, to{10, -5, 300, 12, 330, 250, -8, 230};
  std::vector<cv::Point2f> cv_from, cv_to;
  for (int i = 0; i < 4; ++i) {
    cv_from.emplace_back(from[2 * i], from[2 * i + 1]);
    cv_to.emplace_back(to[2 * i], to[2 * i + 1]);
  }
  const cv::Matx33d fit = ToMatx(HomographyFromCorners(from, to)), cv_fit(cv::getPerspectiveTransform(cv_from, cv_to));
  for (int i = 0; i < 9; ++i) EXPECT_NEAR(fit.val[i], cv_fit.val[i], 1e-9 * (1 + std::abs(cv_fit.val[i])));
  Domain d;
  ASSERT_TRUE(DomainFromCaptureTime("20130502_071500.jpg", &d));
  EXPECT_EQ(d, Domain::kTwilight);
  ASSERT_TRUE(DomainFromCaptureTime("cam/20130519_142000.jpg", &d));
  EXPECT_EQ(d, Domain::kDay);
  ASSERT_TRUE(DomainFromCaptureTime("2012_0104_23400.jpg", &d));
  EXPECT_EQ(d, Domain::kNight);
  EXPECT_FALSE(DomainFromCaptureTime("photo.jpg", &d));
}

// Seeded conditions depend only on the caller's generator, not on OpenCV's global RNG (which RANSAC advances).
TEST(Augment, SyntheticDomainsAreReproducibleFromTheirSeed) {
  const cv::Mat base(48, 64, CV_8UC3, cv::Scalar(120, 140, 160));
  for (const Domain d : {Domain::kNight, Domain::kSnow}) {
    cv::Mat first = base.clone(), second = base.clone();
    std::mt19937 rng1(7), rng2(7);
    ApplySyntheticDomain(&first, d, &rng1);
    PhotometricDistortion(&first, &rng1);
    cv::theRNG().next();  // what a RANSAC call in between does
    ApplySyntheticDomain(&second, d, &rng2);
    PhotometricDistortion(&second, &rng2);
    EXPECT_EQ(cv::norm(first, second, cv::NORM_INF), 0) << DomainName(d);
    EXPECT_GT(cv::norm(first, base, cv::NORM_INF), 0) << DomainName(d);
  }
}

TEST(Losses, GradientReversalFlipsTheGradient) {
  auto x = torch::ones({3}, torch::requires_grad());
  GradientReversal(x, 0.5).sum().backward();
  EXPECT_TRUE(torch::allclose(x.grad(), torch::full({3}, -0.5)));
  const auto t = DetectorTargets({10.2f, 3.0f}, 16, 24);
  EXPECT_EQ(t[0][1].item<int64_t>(), 3 * 8 + 2);
  EXPECT_EQ(t[1][1].item<int64_t>(), 64);
}

TEST(Losses, ConfusionLossMovesTheFeaturesNotTheClassifier) {
  torch::manual_seed(3);
  DomainClassifier classifier(16, 5);
  const torch::Tensor features = torch::randn({4, 16, 3, 4}, torch::requires_grad());
  const torch::Tensor loss = DomainConfusionLoss(classifier, features);
  EXPECT_GE(loss.item<double>(), std::log(5.0) - 1e-6);  // cross-entropy against uniform >= its entropy
  loss.backward();
  ASSERT_TRUE(features.grad().defined());
  EXPECT_GT(features.grad().abs().sum().item<double>(), 0);
  for (const auto& p : classifier->parameters()) {
    EXPECT_TRUE(p.requires_grad());  // restored for the classifier's own updates
    EXPECT_FALSE(p.grad().defined());
  }
  // A classifier whose output is uniform is at the minimum, ln 5.
  for (auto& p : classifier->parameters()) p.data().zero_();
  EXPECT_NEAR(DomainConfusionLoss(classifier, features).item<double>(), std::log(5.0), 1e-6);
  Stage1Options o;
  o.run_dir = "run";
  EXPECT_NO_THROW(o.Check());
  EXPECT_THROW(ParseDomainObjective("flip"), std::invalid_argument);
  EXPECT_EQ(ParseDomainObjective("confusion"), DomainObjective::kConfusion);
  EXPECT_EQ(DescriptorLossName(ParseDescriptorLoss("hinge")), "hinge");
  o.detector_weight = -1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

TEST(Losses, DescriptorLossPrefersCorrespondingCells) {
  torch::manual_seed(0);
  const auto d =
      torch::nn::functional::normalize(torch::randn({16, 3, 4}), torch::nn::functional::NormalizeFuncOptions().dim(0));
  const auto valid = torch::ones({3, 4});
  const double same = DescriptorHingeLoss(d, d, IdentityHomography(), 16, valid).item<double>();
  const double shuffled = DescriptorHingeLoss(d, d.flip(2), IdentityHomography(), 16, valid).item<double>();
  EXPECT_LT(same, shuffled);
}

// One-hot (orthogonal) cell descriptors: the loss has a closed form, -log(e^(1/t) / (e^(1/t) + n - 1)).
TEST(Losses, CellNceLossHasItsClosedFormAndFollowsTheWarp) {
  const int h = 3, w = 4, n = h * w;
  const auto d = torch::eye(n).view({n, h, w});  // cell k has descriptor e_k
  const auto valid = torch::ones({h, w});
  const double t = 0.1;
  const double expected = -std::log(std::exp(1 / t) / (std::exp(1 / t) + n - 1));
  EXPECT_NEAR(DescriptorNceLoss(d, d, IdentityHomography(), 16, valid, t).item<double>(), expected, 1e-4);
  // B is A moved one cell (16 px) to the right: with that H the loss is at its minimum on the cells that stay inside;
  // with the identity it is not.
  const auto shifted = torch::roll(d, 1, 2);
  const Homography right{1, 0, 16, 0, 1, 0, 0, 0, 1};
  auto valid_shifted = torch::ones({h, w});
  valid_shifted.select(1, 0).zero_();  // the column that came in from outside
  EXPECT_NEAR(DescriptorNceLoss(d, shifted, right, 16, valid_shifted, t).item<double>(), expected, 1e-4);
  EXPECT_GT(DescriptorNceLoss(d, shifted, IdentityHomography(), 16, valid_shifted, t).item<double>(), expected + 1);
  EXPECT_THROW(DescriptorNceLoss(d, d, IdentityHomography(), 16, valid, 0.0), std::invalid_argument);
}

TEST(Losses, KeypointNceLossIsLowestUnderTheTrueWarp) {
  torch::manual_seed(1);
  const int W = 64, H = 48;
  const auto fa = torch::randn({32, H / 8, W / 8});
  const auto fb = torch::roll(fa, 1, 2);  // B = A moved one 1/8 cell = 8 px to the right
  const Homography right{1, 0, 8, 0, 1, 0, 0, 0, 1};
  const auto valid = torch::ones({H, W});
  std::vector<float> kps;
  for (int y = 10; y < 40; y += 9) {
    for (int x = 10; x < 48; x += 7) kps.insert(kps.end(), {static_cast<float>(x), static_cast<float>(y)});
  }
  const double truth = KeypointNceLoss(fa, fb, kps, right, valid, 0.1).item<double>();
  const double wrong = KeypointNceLoss(fa, fb, kps, IdentityHomography(), valid, 0.1).item<double>();
  EXPECT_LT(truth, wrong);
  // Keypoints warped outside B (or onto invalid pixels) are skipped: none left gives 0.
  const Homography away{1, 0, 1000, 0, 1, 0, 0, 0, 1};
  EXPECT_EQ(KeypointNceLoss(fa, fb, kps, away, valid, 0.1).item<double>(), 0.0);
  EXPECT_EQ(KeypointNceLoss(fa, fb, kps, right, torch::zeros({H, W}), 0.1).item<double>(), 0.0);
}

// Multi-view pairs of a real scene (castle-P30, training data): the crops' F, from the ground-truth cameras through
// the resize and the crop, agrees with SIFT's ratio-tested matches of the two crops.
TEST(TrainingSet, MultiviewPairsCarryTheirCropsEpipolarGeometry) {
  SUPERNCN_REQUIRE_SHARED_DATA(scene, "train/multiview/strecha_castle-P30");
  DatasetOptions o;
  o.multiview_dirs = {scene};
  o.multiview_max_gap = 1;
  o.adaptation_warps = 1;
  o.crop_width = 320;
  o.crop_height = 240;
  const TrainingSet set(o);
  EXPECT_GE(set.num_multiview_images(), 20);
  EXPECT_EQ(set.num_multiview_pairs(), set.num_multiview_images() - 1);
  std::mt19937 rng(11);
  const auto sift = cv::SIFT::create();
  int checked = 0;
  for (int k = 0; k < 6; ++k) {
    const PairSample s = set.Sample(&rng);
    ASSERT_TRUE(s.F.has_value());
    EXPECT_EQ(s.gray_a.size(), cv::Size(320, 240));
    EXPECT_FALSE(s.keypoints_a.empty());
    cv::Mat a8, b8;
    s.gray_a.convertTo(a8, CV_8U, 255);
    s.gray_b.convertTo(b8, CV_8U, 255);
    std::vector<cv::KeyPoint> ka, kb;
    cv::Mat da, db;
    sift->detectAndCompute(a8, cv::noArray(), ka, da);
    sift->detectAndCompute(b8, cv::noArray(), kb, db);
    if (da.empty() || db.empty()) continue;
    std::vector<std::vector<cv::DMatch>> knn;
    cv::BFMatcher(cv::NORM_L2).knnMatch(da, db, knn, 2);
    std::vector<double> distances;
    for (const auto& m : knn) {
      if (m.size() < 2 || m[0].distance > 0.7f * m[1].distance) continue;
      const cv::Point2f pa = ka[m[0].queryIdx].pt, pb = kb[m[0].trainIdx].pt;  // OpenCV: centres at integers
      distances.push_back(EpipolarLineDistance(*s.F, pa.x, pa.y, pb.x, pb.y));
    }
    if (distances.size() < 20) continue;
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    EXPECT_LT(distances[distances.size() / 2], 1.5) << "pair " << k << ": " << distances.size() << " SIFT matches";
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

TEST(Training, LearningRateIsConstantUntilTheDecayThenFollowsACosineToItsFinalFraction) {
  EXPECT_DOUBLE_EQ(LearningRateAt(0, 100, 1e-3, 0, 0.1), 1e-3);  // no decay
  EXPECT_DOUBLE_EQ(LearningRateAt(99, 100, 1e-3, 0, 0.1), 1e-3);
  EXPECT_DOUBLE_EQ(LearningRateAt(59, 100, 1e-3, 60, 0.1), 1e-3);
  EXPECT_DOUBLE_EQ(LearningRateAt(60, 100, 1e-3, 60, 0.1), 1e-3);
  EXPECT_NEAR(LearningRateAt(80, 100, 1e-3, 60, 0.1), 0.55e-3, 1e-12);  // half way: the mean of start and end
  EXPECT_NEAR(LearningRateAt(100, 100, 1e-3, 60, 0.1), 1e-4, 1e-12);
  for (int s = 60; s < 100; ++s)
    EXPECT_LT(LearningRateAt(s + 1, 100, 1e-3, 60, 0.1), LearningRateAt(s, 100, 1e-3, 60, 0.1));
}

// The model teacher: the strongest maxima of the model's adapted keypoint map (the matcher's KeypointProbabilityMap),
// seeded by the caller's generator, mapped back from the network's grid to the image's pixels; a file that is not a
// model is refused, naming it.
TEST(KeypointTeacher, ModelTeacherLabelsTheModelsAdaptedMapMaxima) {
  testing::TempDir dir;
  torch::manual_seed(4);
  ModelArchitecture arch;
  arch.features.stem_channels = 8;
  arch.features.batch_norm = true;
  SuperNCNModel model(arch);
  model->eval();
  SaveCheckpoint(dir.File("teacher.pt"), model, {}, /*trained=*/true);
  DatasetOptions options;
  options.photo_dirs = {dir.File("unused")};
  options.adaptation_warps = 3;
  options.teacher_model = dir.File("teacher.pt");
  const KeypointTeacher teacher(options);
  cv::Mat gray(128, 160, CV_8U);
  cv::randu(gray, 0, 255);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 2);
  std::mt19937 rng(9), same(9);
  const auto keypoints = teacher.Keypoints(gray, 50, &rng);
  ASSERT_EQ(keypoints.size(), 50u);
  cv::Mat image;
  gray.convertTo(image, CV_32F, 1.0 / 255);
  const auto expected = StrongestLocalMaxima(KeypointProbabilityMap(model->features, image, 3, same()), 50);
  ASSERT_EQ(expected.size(), keypoints.size());
  for (size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(keypoints[i], expected[i]) << i;
  // A size off the network's grid (150 x 100 runs at 144 x 96): the labels stay inside the image.
  const cv::Mat odd = gray(cv::Rect(0, 0, 150, 100)).clone();
  const auto scaled = teacher.Keypoints(odd, 50, &rng);
  EXPECT_FALSE(scaled.empty());
  for (const auto& p : scaled) {
    EXPECT_GE(p.x, 0);
    EXPECT_LE(p.x, 149);
    EXPECT_GE(p.y, 0);
    EXPECT_LE(p.y, 99);
  }
  std::ofstream(dir.File("not_a_model.pt")) << "text";
  for (const std::string name : {"not_a_model.pt", "missing.pt"}) {
    options.teacher_model = dir.File(name);
    try {
      const KeypointTeacher refused(options);
      ADD_FAILURE() << name << " was accepted as a teacher";
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
}

// A few iterations on tiny images: the losses are finite and go down.
TEST(Training, SmokeStage1And2LossesAreFiniteAndDecrease) {
  testing::TempDir dir;
  WriteTexturedImages(dir.File("photos"), 6, 160, 128);
  WriteTexturedImages(dir.File("webcam/cam0"), 3, 160, 128);
  Stage1Options o;
  o.data.photo_dirs = {dir.File("photos")};
  o.data.webcam_dirs = {dir.File("webcam/cam0")};
  o.data.crop_width = 96;
  o.data.crop_height = 64;
  o.data.max_side = 160;
  o.data.adaptation_warps = 2;
  o.steps = 24;
  o.batch_pairs = 2;
  o.learning_rate = 1e-3;
  o.checkpoint_every = 12;
  o.stem_channels = 8;
  o.batch_norm = true;  // the v7 recipe
  o.run_dir = dir.File("run");
  TrainStage1(o);
  const std::vector<double> losses = testing::ReadLossColumn(dir.File("run/log.csv"));
  ASSERT_EQ(losses.size(), 24u);
  for (double l : losses) EXPECT_TRUE(std::isfinite(l));
  const double first = (losses[0] + losses[1] + losses[2] + losses[3]) / 4;
  const double last = (losses[20] + losses[21] + losses[22] + losses[23]) / 4;
  EXPECT_LT(last, first);
  // Resuming continues from the saved step, here with the adversary's extra steps and the decay switched on.
  o.steps = 26;
  o.domain_steps = 2;
  o.lr_decay_start = 24;
  TrainStage1(o);
  EXPECT_TRUE(std::filesystem::exists(dir.File("run/stage1_adam_a.pt")));
  EXPECT_TRUE(std::filesystem::exists(dir.File("run/stage1_adam_b.pt")));
  EXPECT_TRUE(std::filesystem::exists(dir.File("run/domain_optimizer.pt")));
  // A run that is done returns before it loads anything (here the images are gone).
  Stage1Options done = o;
  done.data.photo_dirs = {dir.File("gone")};
  done.data.webcam_dirs = {};
  EXPECT_NO_THROW(TrainStage1(done));
  EXPECT_EQ(ReadRunState(dir.File("run/state.json")).at("step").get<int>(), 26);
  // A resume that asks for another architecture is refused, not silently retrained.
  o.batch_norm = false;
  o.steps = 28;
  EXPECT_THROW(TrainStage1(o), std::invalid_argument);
  EXPECT_EQ(ReadRunState(dir.File("run/state.json")).at("step").get<int>(), 26);
  // A continuation with the BatchNorm statistics frozen trains the weights and keeps the statistics.
  o.batch_norm = true;
  o.freeze_batch_norm = true;
  const LoadedModel before = LoadCheckpoint(dir.File("run/stage1.pt"));
  TrainStage1(o);
  const LoadedModel after = LoadCheckpoint(dir.File("run/stage1.pt"));
  const auto after_buffers = after.model->named_buffers(), after_parameters = after.model->named_parameters();
  int running_statistics = 0;
  for (const auto& item : before.model->named_buffers()) {
    if (item.key().find("running_") == std::string::npos) continue;
    ++running_statistics;
    EXPECT_TRUE(torch::equal(item.value(), after_buffers[item.key()])) << item.key();
  }
  EXPECT_GT(running_statistics, 0);
  EXPECT_FALSE(torch::equal(before.model->named_parameters()["features.encoder.conv1a.weight"],
                            after_parameters["features.encoder.conv1a.weight"]));
  // Freezing statistics a run does not have yet is refused before anything is written.
  o.run_dir = dir.File("fresh_run");
  EXPECT_THROW(TrainStage1(o), std::invalid_argument);
  EXPECT_FALSE(std::filesystem::exists(dir.File("fresh_run")));
  o.run_dir = dir.File("run");
  o.freeze_batch_norm = false;

  // Stage 2 on the shipped model's stage-1 network: 24 steps on tiny images can collapse the descriptors to one
  // vector, and so can a random network's (here its positive and negative scores agreed to 1e-7: no NC can tell
  // them apart, and the loss's "decrease" was float noise).
  const std::string shipped = testing::SourceDir() + "/models/superncn_v9.pt";
  ASSERT_TRUE(std::filesystem::exists(shipped)) << shipped;
  const LoadedModel stage1 = LoadCheckpoint(shipped);
  NcOptions nc;
  nc.data = o.data;
  nc.features_checkpoint = shipped;
  nc.num_pairs = 8;
  nc.steps = 20;
  nc.batch = 4;
  nc.learning_rate = 1e-2;
  // Trains stage 2 into run_dir and checks that its loss fell over the 20 steps and that it wrote a trained model.
  auto train_and_check = [&](const std::string& run) {
    nc.run_dir = dir.File(run);
    nc.output_model = dir.File(run + "_model.pt");
    TrainNeighbourhoodConsensus(nc);
    const std::vector<double> losses = testing::ReadLossColumn(dir.File(run + "/nc_log.csv"));
    EXPECT_EQ(losses.size(), 20u) << run;
    if (losses.size() == 20u) {
      EXPECT_LT(losses.back() + losses[18], losses[0] + losses[1]) << run;
    }
    LoadedModel model = LoadCheckpoint(nc.output_model);
    EXPECT_TRUE(model.trained) << run;
    return model;
  };
  const LoadedModel m = train_and_check("nc");
  // Stage 1's BatchNorm statistics travel into the final model with its weights.
  const auto stage1_buffers = stage1.model->named_buffers(), final_buffers = m.model->named_buffers();
  ASSERT_EQ(final_buffers.size(), stage1_buffers.size());
  for (const auto& item : stage1_buffers)
    EXPECT_TRUE(torch::equal(item.value(), final_buffers[item.key()])) << item.key();

  // The same stage 2 in sparse mode (the matcher's default path) learns as well.
  nc.sparse = true;
  train_and_check("nc_sparse");
}

}  // namespace
}  // namespace superncn
