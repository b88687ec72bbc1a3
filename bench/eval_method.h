// The matchers under evaluation behind one interface, each computing per-image features once and caching them across
// pairs (keyed by EvalView::key). All see the same 8-bit images at the evaluation resolution and return matched points
// in COLMAP's convention ((0,0) = top-left corner of that image).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

#include "bench/classical_features.h"
#include "matcher/superncn_matcher.h"
#include "refinement/keypoint_adjustment.h"

namespace superncn {

struct EvalView {
  std::string key;  // identifies the image for the caches (a file path, or a name for a synthetic warp)
  cv::Mat gray;     // 8-bit, evaluation resolution
};
using ViewPair = std::pair<const EvalView*, const EvalView*>;

// Wall time of a method, by stage.
struct MethodTimes {
  double features = 0;  // per-image work: detection / description / encoder
  double matching = 0;  // per-pair work: matching / NC / merge
  int images = 0, pairs = 0;
};

class EvalMethod {
 public:
  virtual ~EvalMethod() = default;
  virtual std::string name() const = 0;
  // Called once per set before Match with every pair of the set (COLMAP's pipeline runs here).
  virtual void Prepare(const std::string& set_id, const std::vector<ViewPair>& pairs) {}
  virtual void Match(const EvalView& a, const EvalView& b, std::vector<cv::Point2f>* pa,
                     std::vector<cv::Point2f>* pb) = 0;
  // The image's keypoints (COLMAP's convention), for repeatability; false when the method has no per-image keypoints.
  virtual bool ImageKeypoints(const EvalView& view, std::vector<cv::Point2f>* keypoints) { return false; }
  const MethodTimes& times() const { return times_; }

 protected:
  MethodTimes times_;
};

// Refinement off, the variants' default (a `_refined` name turns it on).
inline KeypointAdjustmentOptions NoRefinement() {
  KeypointAdjustmentOptions o;
  o.enabled = false;
  return o;
}

using PointMatchFunction =
    std::function<void(const EvalView&, const EvalView&, std::vector<cv::Point2f>*, std::vector<cv::Point2f>*)>;
// Wraps a function (tests, known answers).
std::unique_ptr<EvalMethod> MakeFunctionMethod(const std::string& name, PointMatchFunction match);
// SIFT / AKAZE + KNN ratio test, ORB + GMS (OpenCV).
std::unique_ptr<EvalMethod> MakeClassicalMethod(const ClassicalOptions& options);
// SuperNCN through the SuperNCNMatcher facade that superncn_colmap_match uses; use_nc false gives the "no NC"
// ablation (stage-1 keypoints + mutual nearest neighbour). label names the weights in the report.
// With refinement.enabled, each pair's matched keypoints are refined on the pair alone (2-view tracks); off by
// default, so that a variant is what its name says.
std::unique_ptr<EvalMethod> MakeSuperNCNMethod(const std::string& label, const std::string& weights,
                                               const SuperNCNMatcherOptions& options, bool use_nc,
                                               bool allow_untrained = false,
                                               const KeypointAdjustmentOptions& refinement = NoRefinement());
// A name ending in `suffix` (e.g. superncn_refined with "_refined"): the suffix removed, true. Else false.
bool StripSuffix(const std::string& suffix, std::string* name);
// The views of a pair that the "_search" variants match (matcher/coordinates.h), the pair as it is first: either
// image at 1/2 or 1/4 of its size; the second turned by 90, 180 or 270 degrees. wide ("_search_wide"): also 1/8,
// and every scale with every turn (28 views).
std::vector<std::pair<ViewTransform, ViewTransform>> ViewSearchCandidates(bool wide);
// "1x90/0.5": a view's turns and scale, for logs.
std::string ViewName(const ViewTransform& t);
std::string ViewPairName(const ViewTransform& a, const ViewTransform& b);
// The method a --methods name asks for: superncn_<preset> (colmap_plugin/presets.h; superncn: the defaults), with
// "_refined" the keypoint refinement, with "_search" / "_search_wide" the test-time view search (each pair matched
// at every ViewSearchCandidates() pair of views, the one with the most matches kept), on the user's options and
// refinement. Throws std::invalid_argument for an unknown name, or for no weights unless allow_untrained.
std::unique_ptr<EvalMethod> MakeNamedSuperNCNMethod(const std::string& method, const std::string& label,
                                                    const std::string& weights, SuperNCNMatcherOptions options,
                                                    KeypointAdjustmentOptions refinement, bool allow_untrained);

// COLMAP's own SIFT (colmap feature_extractor + matches_importer on the CPU, work_dir for its images and database);
// the raw matches (before COLMAP's verification) are read back from the database.
std::unique_ptr<EvalMethod> MakeColmapSiftMethod(const std::string& work_dir, int num_threads);
// A baseline by its --methods name: colmap_sift (its work folder `work_dir`/colmap_sift) or a classical method
// (sift, akaze, orb_gms). Throws std::invalid_argument for another name.
std::unique_ptr<EvalMethod> MakeBaselineMethod(const std::string& name, const std::string& work_dir, int num_threads);

}  // namespace superncn
