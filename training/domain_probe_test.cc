#include "training/domain_probe.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "matcher/superncn_matcher.h"
#include "tests/test_support.h"
#include "training/dataset.h"
#include "util/image_files.h"

namespace superncn {
namespace {

// A small probe on real images: skimage's photos in four synthetic conditions, chamonix's captures labelled by their
// capture times to train on, courbevoie's to test on.
class DomainProbeTest : public ::testing::Test {
 protected:
  static DomainProbeOptions SmallProbe(const std::string& model, const std::string& photos,
                                       const std::string& train_cam, const std::string& test_cam) {
    DomainProbeOptions o;
    o.model_path = model;
    o.photo_dirs = {photos};
    o.train_webcam_dirs = {train_cam};
    o.test_webcam_dirs = {test_cam};
    o.validation_fraction = 0.2;
    o.width = 128;
    o.height = 96;
    o.epochs = 60;
    return o;
  }
};

// The captures of dir per domain (those whose names carry a capture time).
std::vector<int> CapturesPerDomain(const std::string& dir) {
  std::vector<int> counts(kNumDomains, 0);
  for (const auto& name : ListImageNames(dir)) {
    Domain d;
    if (DomainFromCaptureTime(name, &d)) ++counts[static_cast<int>(d)];
  }
  return counts;
}

int Sum(const std::vector<int>& v) { return std::accumulate(v.begin(), v.end(), 0); }

// The shipped model's twin without domain adaptation still shows the conditions: the probe fits its training
// features well above always naming the largest class. The shipped model hides them: its probe stays clearly below
// the twin's. The counts follow the splits, and the probe is seeded.
TEST_F(DomainProbeTest, TheTwinWithoutAdaptationShowsTheConditionsTheShippedModelHidesThem) {
  SUPERNCN_REQUIRE_SHARED_DATA(photos, "train/photos/debian/skimage");
  SUPERNCN_REQUIRE_SHARED_DATA(chamonix, "train/webcam/chamonix");
  SUPERNCN_REQUIRE_SHARED_DATA(courbevoie, "train/webcam/courbevoie");
  const std::string shipped = DefaultWeightsPath();
  const std::string twin = (std::filesystem::path(shipped).parent_path() / "superncn_v9_noda.pt").string();
  ASSERT_TRUE(std::filesystem::exists(twin)) << twin;
  const DomainProbeOptions o = SmallProbe(twin, photos, chamonix, courbevoie);
  const DomainProbeResult r = RunDomainProbe(o);
  // Every photo in four conditions; the held-out photos (the trainer's split) test, the others train.
  const int photos_total = static_cast<int>(ListImageNames(photos).size());
  const int held_out =
      static_cast<int>(ValidationSplit(ListImageNames(photos), o.validation_fraction, o.split_seed).size());
  ASSERT_GT(held_out, 0);
  std::vector<int> train_counts = CapturesPerDomain(chamonix);
  for (const Domain d : {Domain::kDay, Domain::kNight, Domain::kFog, Domain::kSnow}) {
    train_counts[static_cast<int>(d)] += photos_total - held_out;
  }
  EXPECT_EQ(r.num_train, Sum(train_counts));
  EXPECT_EQ(r.num_test, 4 * held_out + Sum(CapturesPerDomain(courbevoie)));
  ASSERT_EQ(r.test_counts.size(), static_cast<size_t>(kNumDomains));
  EXPECT_EQ(Sum(r.test_counts), r.num_test);
  EXPECT_DOUBLE_EQ(r.chance,
                   static_cast<double>(*std::max_element(r.test_counts.begin(), r.test_counts.end())) / r.num_test);
  const double train_majority =
      static_cast<double>(*std::max_element(train_counts.begin(), train_counts.end())) / r.num_train;
  EXPECT_GT(r.train_accuracy, train_majority + 0.15) << "largest class " << train_majority;
  const DomainProbeResult adapted = RunDomainProbe(SmallProbe(shipped, photos, chamonix, courbevoie));
  EXPECT_LT(adapted.train_accuracy, r.train_accuracy - 0.1) << "twin " << r.train_accuracy;
  std::cout << "probe train / test accuracy: twin " << r.train_accuracy << " / " << r.test_accuracy << ", shipped "
            << adapted.train_accuracy << " / " << adapted.test_accuracy << ", largest class " << train_majority << "\n";
  const DomainProbeResult again = RunDomainProbe(o);
  EXPECT_DOUBLE_EQ(again.train_accuracy, r.train_accuracy);
  EXPECT_DOUBLE_EQ(again.test_accuracy, r.test_accuracy);
}

TEST(DomainProbeOptions, RefusesWhatCannotRunNamingTheField) {
  DomainProbeOptions o;
  o.photo_dirs = {"photos"};
  EXPECT_THROW(o.Check(), std::invalid_argument);  // no model
  o.model_path = "model.pt";
  EXPECT_NO_THROW(o.Check());
  o.width = 100;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.width = 256;
  o.epochs = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.epochs = 1;
  o.photo_dirs.clear();
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
