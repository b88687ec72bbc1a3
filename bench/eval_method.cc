#include "bench/eval_method.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "colmap_db/colmap_runner.h"
#include "colmap_db/database.h"
#include "colmap_plugin/feature_adjustment.h"
#include "colmap_plugin/presets.h"
#include "util/timer.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

class FunctionMethod : public EvalMethod {
 public:
  FunctionMethod(std::string name, PointMatchFunction match) : name_(std::move(name)), match_(std::move(match)) {}
  std::string name() const override { return name_; }
  void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
             std::vector<cv::Point2f>* pb) override {
    const auto t0 = Clock::now();
    match_(a, b, pa, pb);
    times_.matching += SecondsSince(t0);
    ++times_.pairs;
  }

 private:
  std::string name_;
  PointMatchFunction match_;
};

// Per-image features computed once: the cache every learned and classical method shares.
template <typename Features>
class CachingMethod : public EvalMethod {
 protected:
  const Features& FeaturesOf(const EvalView& v) {
    return FeaturesOf(v.key, [&] { return v.gray; });
  }
  // The features of the image that image() makes, cached under `key`; image() runs only when they are not cached.
  const Features& FeaturesOf(const std::string& key, const std::function<cv::Mat()>& image) {
    auto it = cache_.find(key);
    if (it == cache_.end()) {
      const auto t0 = Clock::now();
      it = cache_.emplace(key, Compute(image())).first;
      times_.features += SecondsSince(t0);
      ++times_.images;
    }
    return it->second;
  }
  virtual Features Compute(const cv::Mat& gray) = 0;

 private:
  std::map<std::string, Features> cache_;
};

class ClassicalEvalMethod : public CachingMethod<ClassicalFeatures> {
 public:
  explicit ClassicalEvalMethod(const ClassicalOptions& options) : options_(options) { options.Check(); }
  std::string name() const override { return ClassicalMethodName(options_.method); }
  void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
             std::vector<cv::Point2f>* pb) override {
    const ClassicalFeatures& fa = FeaturesOf(a);
    const ClassicalFeatures& fb = FeaturesOf(b);
    const auto t0 = Clock::now();
    for (const auto& m : MatchClassical(fa, fb, options_)) {
      pa->push_back(fa.keypoints[m.idx1].pt + cv::Point2f(0.5f, 0.5f));  // OpenCV -> COLMAP convention
      pb->push_back(fb.keypoints[m.idx2].pt + cv::Point2f(0.5f, 0.5f));
    }
    times_.matching += SecondsSince(t0);
    ++times_.pairs;
  }
  bool ImageKeypoints(const EvalView& view, std::vector<cv::Point2f>* keypoints) override {
    for (const auto& k : FeaturesOf(view).keypoints) keypoints->push_back(k.pt + cv::Point2f(0.5f, 0.5f));
    return true;
  }

 private:
  ClassicalFeatures Compute(const cv::Mat& gray) override { return DetectClassical(gray, options_); }
  ClassicalOptions options_;
};

class SuperNCNMethod : public CachingMethod<ExtractedFeatures> {
 public:
  SuperNCNMethod(std::string label, const std::string& weights, const SuperNCNMatcherOptions& options, bool use_nc,
                 bool allow_untrained, const KeypointAdjustmentOptions& refinement)
      : label_(std::move(label)),
        matcher_(options, weights, allow_untrained),
        use_nc_(use_nc),
        refinement_(refinement) {
    refinement.Check();
  }
  std::string name() const override { return label_; }
  void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
             std::vector<cv::Point2f>* pb) override {
    const ExtractedFeatures& fa = FeaturesOf(a);
    const ExtractedFeatures& fb = FeaturesOf(b);
    const auto t0 = Clock::now();
    const MatchedKeypoints m = use_nc_ ? matcher_.Match(fa, fb) : matcher_.MatchMutualNearest(fa, fb);
    std::vector<float> ka = fa.keypoints, kb = fb.keypoints;
    if (refinement_.enabled) {
      // The pair alone makes the tracks: each match's lower-scoring keypoint moves onto the other's feature.
      std::vector<FeatureArrays> arrays = {SuperNCNMatcher::ToArrays(fa), SuperNCNMatcher::ToArrays(fb)};
      const EvalView* views[2] = {&a, &b};
      AdjustTrackedKeypoints(
          refinement_, {{0, 1, m.matches}}, {1, 1}, [&](int i) { return DenseOf(*views[i]); }, &arrays);
      ka = arrays[0].keypoints;
      kb = arrays[1].keypoints;
    }
    for (const auto& [ia, ib] : m.matches) {
      pa->emplace_back(ka[2 * ia], ka[2 * ia + 1]);
      pb->emplace_back(kb[2 * ib], kb[2 * ib + 1]);
    }
    times_.matching += SecondsSince(t0);
    ++times_.pairs;
  }
  bool ImageKeypoints(const EvalView& view, std::vector<cv::Point2f>* keypoints) override {
    const ExtractedFeatures& f = FeaturesOf(view);
    for (int i = 0; i < f.num_keypoints(); ++i) keypoints->emplace_back(f.keypoints[2 * i], f.keypoints[2 * i + 1]);
    return true;
  }

 protected:
  SuperNCNMatcher& matcher() { return matcher_; }
  bool use_nc() const { return use_nc_; }

 private:
  ExtractedFeatures Compute(const cv::Mat& gray) override { return matcher_.Extract(gray); }
  const DenseFeatures& DenseOf(const EvalView& v) {
    auto it = dense_.find(v.key);
    if (it == dense_.end())
      it = dense_.emplace(v.key, matcher_.ExtractDenseFeatures(v.gray, 1, refinement_.feature_stride)).first;
    return it->second;
  }
  std::string label_;
  SuperNCNMatcher matcher_;
  bool use_nc_;
  KeypointAdjustmentOptions refinement_;
  std::map<std::string, DenseFeatures> dense_;
};

// The test-time search over views (ViewSearchCandidates): each pair is matched at every candidate and the one with
// the most matches is kept, its points mapped back to the images. Refinement is not searched.
class ViewSearchMethod : public SuperNCNMethod {
 public:
  ViewSearchMethod(bool wide, std::string label, const std::string& weights, const SuperNCNMatcherOptions& options,
                   bool use_nc, bool allow_untrained)
      : SuperNCNMethod(std::move(label), weights, options, use_nc, allow_untrained, NoRefinement()),
        candidates_(ViewSearchCandidates(wide)) {}
  void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
             std::vector<cv::Point2f>* pb) override {
    size_t best = 0;
    MatchedKeypoints best_matches;
    for (size_t c = 0; c < candidates_.size(); ++c) {
      const ExtractedFeatures& fa = ViewFeatures(a, candidates_[c].first);
      const ExtractedFeatures& fb = ViewFeatures(b, candidates_[c].second);
      const auto t0 = Clock::now();
      MatchedKeypoints m = use_nc() ? matcher().Match(fa, fb) : matcher().MatchMutualNearest(fa, fb);
      times_.matching += SecondsSince(t0);
      if (c == 0 || m.matches.size() > best_matches.matches.size()) best = c, best_matches = std::move(m);
    }
    const auto& [ta, tb] = candidates_[best];
    const ExtractedFeatures& fa = ViewFeatures(a, ta);
    const ExtractedFeatures& fb = ViewFeatures(b, tb);
    for (const auto& [ia, ib] : best_matches.matches) {
      const cv::Point2d p = ViewToImage(ta, a.gray.cols, a.gray.rows, {fa.keypoints[2 * ia], fa.keypoints[2 * ia + 1]});
      const cv::Point2d q = ViewToImage(tb, b.gray.cols, b.gray.rows, {fb.keypoints[2 * ib], fb.keypoints[2 * ib + 1]});
      pa->emplace_back(static_cast<float>(p.x), static_cast<float>(p.y));
      pb->emplace_back(static_cast<float>(q.x), static_cast<float>(q.y));
    }
    std::fprintf(stderr, "view search: %s | %s: %s (%zu matches)\n", a.key.c_str(), b.key.c_str(),
                 ViewPairName(ta, tb).c_str(), best_matches.matches.size());
    ++times_.pairs;
  }

 private:
  const ExtractedFeatures& ViewFeatures(const EvalView& v, const ViewTransform& t) {
    return FeaturesOf(v.key + "|" + ViewName(t), [&] { return ApplyViewTransform(v.gray, t); });
  }
  std::vector<std::pair<ViewTransform, ViewTransform>> candidates_;
};

class ColmapSiftMethod : public EvalMethod {
 public:
  ColmapSiftMethod(std::string work_dir, int num_threads) : work_dir_(std::move(work_dir)), threads_(num_threads) {}
  std::string name() const override { return "colmap_sift"; }

  void Prepare(const std::string& set_id, const std::vector<ViewPair>& pairs) override {
    const fs::path dir = fs::path(work_dir_) / set_id;
    fs::remove_all(dir);
    fs::create_directories(dir / "images");
    std::map<std::string, std::string> file_of_key;
    std::vector<std::pair<std::string, std::string>> pair_names;
    auto file_for = [&](const EvalView& v) {
      auto it = file_of_key.find(v.key);
      if (it != file_of_key.end()) return it->second;
      char name[32];
      std::snprintf(name, sizeof(name), "%05zu.png", file_of_key.size());
      if (!cv::imwrite((dir / "images" / name).string(), v.gray)) {
        throw std::runtime_error((dir / "images" / name).string() + ": cannot write");
      }
      return file_of_key.emplace(v.key, name).first->second;
    };
    for (const auto& [a, b] : pairs) pair_names.emplace_back(file_for(*a), file_for(*b));
    const std::string db_path = (dir / "database.db").string(), pairs_path = (dir / "pairs.txt").string();
    WritePairsFile(pairs_path, pair_names);
    const ColmapRunner colmap;
    auto t0 = Clock::now();
    colmap.ExtractSift(db_path, (dir / "images").string(), threads_);
    times_.features += SecondsSince(t0);
    times_.images += static_cast<int>(file_of_key.size());
    t0 = Clock::now();
    colmap.MatchSift(db_path, ImagePairing::kExhaustive, pairs_path, 0, threads_);
    times_.matching += SecondsSince(t0);
    // Read everything back: raw matches in the image coordinates COLMAP stored (its convention, as ours).
    const Database db = Database::Open(db_path, Database::Mode::kReadOnly);
    std::map<std::string, image_t> id_of_file;
    for (const auto& image : db.ReadAllImages()) id_of_file[image.name] = image.image_id;
    std::map<image_t, Keypoints> keypoints;  // each image's keypoints read once, not once per pair
    auto keypoints_of = [&](image_t id) -> const Keypoints& {
      auto it = keypoints.find(id);
      return it != keypoints.end() ? it->second : keypoints.emplace(id, db.ReadKeypoints(id)).first->second;
    };
    matches_.clear();
    for (const auto& [a, b] : pairs) {
      const image_t ia = id_of_file.at(file_of_key.at(a->key)), ib = id_of_file.at(file_of_key.at(b->key));
      const Keypoints& ka = keypoints_of(ia);
      const Keypoints& kb = keypoints_of(ib);
      auto& [pa, pb] = matches_[{a->key, b->key}];
      for (const FeatureMatch& m : db.ReadMatches(ia, ib)) {
        pa.emplace_back(ka.data[m.idx1 * ka.cols], ka.data[m.idx1 * ka.cols + 1]);
        pb.emplace_back(kb.data[m.idx2 * kb.cols], kb.data[m.idx2 * kb.cols + 1]);
      }
    }
    times_.pairs += static_cast<int>(pairs.size());
  }

  void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
             std::vector<cv::Point2f>* pb) override {
    const auto it = matches_.find({a.key, b.key});
    if (it == matches_.end())
      throw std::logic_error("colmap_sift: pair " + a.key + " / " + b.key + " was not prepared");
    *pa = it->second.first;
    *pb = it->second.second;
  }

 private:
  std::string work_dir_;
  int threads_;
  std::map<std::pair<std::string, std::string>, std::pair<std::vector<cv::Point2f>, std::vector<cv::Point2f>>> matches_;
};

}  // namespace

std::unique_ptr<EvalMethod> MakeFunctionMethod(const std::string& name, PointMatchFunction match) {
  return std::make_unique<FunctionMethod>(name, std::move(match));
}
std::unique_ptr<EvalMethod> MakeClassicalMethod(const ClassicalOptions& options) {
  return std::make_unique<ClassicalEvalMethod>(options);
}
std::unique_ptr<EvalMethod> MakeSuperNCNMethod(const std::string& label, const std::string& weights,
                                               const SuperNCNMatcherOptions& options, bool use_nc, bool allow_untrained,
                                               const KeypointAdjustmentOptions& refinement) {
  return std::make_unique<SuperNCNMethod>(label, weights, options, use_nc, allow_untrained, refinement);
}
std::vector<std::pair<ViewTransform, ViewTransform>> ViewSearchCandidates(bool wide) {
  std::vector<std::pair<ViewTransform, ViewTransform>> out;
  const std::vector<double> scales = wide ? std::vector<double>{0.5, 0.25, 0.125} : std::vector<double>{0.5, 0.25};
  for (int turns = 0; turns < 4; ++turns) {
    out.push_back({{}, {turns, 1.0}});
    if (turns > 0 && !wide) continue;
    for (const double scale : scales) {
      out.push_back({{}, {turns, scale}});
      out.push_back({{0, scale}, {turns, 1.0}});
    }
  }
  return out;
}

std::string ViewName(const ViewTransform& t) {
  char name[48];
  std::snprintf(name, sizeof(name), "%dx90/%.3g", t.quarter_turns, t.scale);
  return name;
}

std::string ViewPairName(const ViewTransform& a, const ViewTransform& b) { return ViewName(a) + " " + ViewName(b); }

std::unique_ptr<EvalMethod> MakeColmapSiftMethod(const std::string& work_dir, int num_threads) {
  return std::make_unique<ColmapSiftMethod>(work_dir, num_threads);
}

std::unique_ptr<EvalMethod> MakeBaselineMethod(const std::string& name, const std::string& work_dir, int num_threads) {
  if (name == "colmap_sift") return MakeColmapSiftMethod(work_dir + "/colmap_sift", num_threads);
  ClassicalOptions classical;
  classical.method = ClassicalMethodFromName(name);
  return MakeClassicalMethod(classical);
}

bool StripSuffix(const std::string& suffix, std::string* name) {
  if (name->size() <= suffix.size() || name->compare(name->size() - suffix.size(), suffix.size(), suffix) != 0) {
    return false;
  }
  name->resize(name->size() - suffix.size());
  return true;
}

std::unique_ptr<EvalMethod> MakeNamedSuperNCNMethod(const std::string& method, const std::string& label,
                                                    const std::string& weights, SuperNCNMatcherOptions options,
                                                    KeypointAdjustmentOptions refinement, bool allow_untrained) {
  std::string variant = method;
  const bool wide_search = StripSuffix("_search_wide", &variant);
  const bool search = wide_search || StripSuffix("_search", &variant);
  refinement.enabled = StripSuffix("_refined", &variant) || refinement.enabled;
  const MatchPreset preset = PresetOfMethodName(variant);
  ApplyMatchPreset(preset, &options, &refinement);
  if (weights.empty() && !allow_untrained) throw std::invalid_argument("no trained weights (pass --weights)");
  if (search) {
    if (refinement.enabled) throw std::invalid_argument(method + ": the view search is not refined");
    return std::make_unique<ViewSearchMethod>(wide_search, label, weights, options, preset.neighbourhood_consensus,
                                              allow_untrained);
  }
  return MakeSuperNCNMethod(label, weights, options, preset.neighbourhood_consensus, allow_untrained, refinement);
}

}  // namespace superncn
