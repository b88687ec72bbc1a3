// The cross-condition homography protocol: pairs (A, B) of one static camera or an image and itself, where B is
// additionally warped by a seeded random homography H (training/augment's generator), so H is the ground truth.
// Metrics per method: share of pairs whose RANSAC homography has mean corner error < 3 / 5 / 10 px, matching
// precision (share of matches within t px under H) at 1..10 px, and the number of matches. A pair where a method finds
// fewer than 4 matches or RANSAC fails counts as a failure (infinite corner error), never dropped.
#pragma once

#include <map>
#include <opencv2/core.hpp>
#include <ostream>
#include <string>
#include <tuple>
#include <vector>

#include "bench/eval_method.h"

namespace superncn {

struct HomographyPair {
  std::string name;  // "a.jpg|b.jpg"
  EvalView a, b;     // 8-bit; B already warped
  cv::Matx33d H;     // A pixel -> B pixel (centres at integer coordinates)
};

// Decodes an image as 8-bit gray (EXIF orientation ignored, as COLMAP) and shrinks its long side to max_size
// (INTER_AREA, never upscaled); original_size receives the decoded size. Throws naming the file.
cv::Mat LoadGray(const std::string& path, int max_size, cv::Size* original_size = nullptr);

// An image loaded by LoadGray at the evaluation size, with the scale back to its stored pixels.
struct ScaledView {
  EvalView view;
  double sx = 1, sy = 1;  // evaluated pixels per stored pixel
};
// Each image loaded once (the protocols match every image in several pairs); references stay valid.
class ScaledViewCache {
 public:
  explicit ScaledViewCache(int max_size) : max_size_(max_size) {}
  const ScaledView& Load(const std::string& path);
  // Points a method returned for `view` (COLMAP's convention at the evaluated size) in OpenCV's pixel-centre
  // convention at the stored size: the frame of the protocols' ground truth.
  static std::vector<cv::Point2d> ToStoredPixelCentres(const ScaledView& view, const std::vector<cv::Point2f>& points);

 private:
  int max_size_;
  std::map<std::string, ScaledView> views_;
};

struct HomographyPairsOptions {
  // Long side the images are resized to.
  int max_image_size = 640;
  // Pairs drawn (seeded) from all (day, night) combinations, or photos taken from a list; <= 0: all.
  int max_pairs = 60;
  // Independent draws (warp and synthetic night) of each photo of a list; the first draw is the one-draw set.
  int draws = 1;
  // Seed of the draw and of the homographies.
  unsigned seed = 2024;

  // Throws std::invalid_argument naming the first field out of range.
  void Check() const;
};

// (day, night) pairs of a static-camera folder by brightness (day >= 120 > night < 85; a camera with fewer than 3
// such images uses its brightest half and darkest quarter), the night image warped.
std::vector<HomographyPair> MakeWebcamDayNightPairs(const std::string& folder, const HomographyPairsOptions& options);
// (day, night) pairs of a static camera labelled by a conditions file (`name day|twilight|night` lines, as
// webcam_frankfurt's conditions.txt): a seeded sample of max_pairs of all day x night combinations, night warped.
std::vector<HomographyPair> MakeConditionPairs(const std::string& folder, const std::string& conditions_file,
                                               const HomographyPairsOptions& options);
// EVD layout: 1/<name>, 2/<name>, h/<stem>.txt with x2 ~ H x1 (original pixels); H is rescaled to the resized images.
std::vector<HomographyPair> MakeEvdPairs(const std::string& folder, const HomographyPairsOptions& options);
// Each listed photo against its own seeded warp, options.draws times (pairs named `photo.jpg`, then `photo.jpg#2`,
// ...); with_night also gives each warp a synthetic night condition.
std::vector<HomographyPair> MakePhotoWarpPairs(const std::vector<std::string>& photo_paths,
                                               const HomographyPairsOptions& options, bool with_night);

struct HomographyMetrics {
  int num_pairs = 0;
  double success_3 = 0, success_5 = 0, success_10 = 0;  // share of pairs, mean corner error below t px
  std::map<int, double> precision;                      // t -> mean over pairs of the share of matches within t px
  double mean_matches = 0;
  double seconds_per_pair = 0;
  // SuperPoint's repeatability at 3 px, mean over pairs: the share of keypoints (of A warped into B and of B warped
  // back into A, those that land inside the other image) with a keypoint of the other image within 3 px; -1 when the
  // method has no per-image keypoints.
  double repeatability_3 = -1;
};

// Repeatability at `threshold` px of two keypoint sets (pixel centres at integers) under H (A -> B); see above.
double Repeatability(const std::vector<cv::Point2f>& ka, const std::vector<cv::Point2f>& kb, const cv::Matx33d& H,
                     const cv::Size& size_a, const cv::Size& size_b, double threshold);

// Mean distance of the image corners mapped by H_est and H_gt (infinity when H_est is empty).
double MeanCornerError(const cv::Matx33d& H_gt, const cv::Mat& H_est, const cv::Size& size);

struct HomographyPairResult {
  std::string name;
  double corner_error = 0;  // infinity on failure
  double precision_3 = 0;   // share of matches within 3 px
  int num_matches = 0;
};

// A --set ("kind:path") with its path absolute and normal, so that two runs' files name a set the same way however
// its path was spelled (relative to the working folder, "..", a trailing "/"). A set without a kind stays as it is.
std::string CanonicalSetName(const std::string& set);

// Per-pair results as tab-separated lines `set method label pair corner_error matches precision_3` (a run's file,
// read back by another run to compare on the same pairs; ReadPairResults gives the sets' CanonicalSetName).
void WritePairResults(std::ostream& out, const std::string& set, const std::string& method, const std::string& label,
                      const std::vector<HomographyPairResult>& results);
struct PairResultsKey {
  std::string set, method, label;
  bool operator<(const PairResultsKey& o) const {
    return std::tie(set, method, label) < std::tie(o.set, o.method, o.label);
  }
};
// Throws naming the file and line on a malformed line.
std::map<PairResultsKey, std::vector<HomographyPairResult>> ReadPairResults(const std::string& path);

// A candidate against a baseline on the same pairs: how many pairs each solves (corner error < threshold px).
struct PairedOutcome {
  int both = 0, only_baseline = 0, only_candidate = 0, neither = 0;
  // Two-sided exact sign test over the pairs only one solves (McNemar's exact test): the chance of a split at least
  // this uneven if neither were better. Small sets move by several pairs between near-identical detectors.
  double p_value = 1;
};
// The same pairs in the same order (the sets are drawn deterministically); throws std::invalid_argument naming the
// first pair whose name differs, or when the sets differ in size.
PairedOutcome ComparePairs(const std::vector<HomographyPairResult>& baseline,
                           const std::vector<HomographyPairResult>& candidate, double threshold);
// The two-sided exact binomial (p = 1/2) p-value of `a` against `b` discordant outcomes.
double SignTestPValue(int a, int b);

// Runs the method on every pair (after method.Prepare(set_id, ...)); per-pair results appended to `per_pair` if given.
HomographyMetrics EvaluateHomography(const std::string& set_id, const std::vector<HomographyPair>& pairs,
                                     EvalMethod* method, std::vector<HomographyPairResult>* per_pair = nullptr);

}  // namespace superncn
