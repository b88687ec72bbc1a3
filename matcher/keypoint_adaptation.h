// Homographic adaptation of the keypoint map at inference (SuperPoint, DeTone et al. 2018, section 5): the map of an
// image is averaged with the maps of seeded random warps of it, each warped back. A peak that a warp moves, blurs or
// removes is weakened; one that follows the scene is kept, so the average's maxima are the repeatable points.
// Torch-free: the network is a callback.
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

namespace superncn {

// The most warps SuperNCNMatcherOptions::keypoint_adaptation_warps accepts (each is one more detector pass).
inline constexpr int kMaxKeypointAdaptationWarps = 64;

// What a warp shows where the image does not reach.
enum class AdaptationBorder {
  kBlack,    // zeros: a network's map needs no mirrored structure, whose false peaks would survive the average
  kReflect,  // the image mirrored: the Shi-Tomasi teacher's labels since v1
};

// num_warps seeded random homographies of a width x height image (pixel centres at integers) from the project's one
// generator (util/homography.h) with AdaptationHomographyOptions(). The same arguments give the same warps.
std::vector<cv::Matx33d> AdaptationHomographies(int num_warps, int width, int height, unsigned seed);
// AdaptationHomographies drawn from the caller's generator (the training teacher's, shared with the rest of its
// sample).
std::vector<cv::Matx33d> DrawAdaptationHomographies(std::mt19937* rng, int num_warps, int width, int height);

// The mean of map (map_of(image), which the caller has already computed) and of map_of(warp of image by H), warped
// back, for each H (image pixel -> warped pixel), over the warps that see each pixel. image and map: CV_32F of the
// image's size. warp_size (empty: the image's) is the size each warp is rendered at: H is followed by the scaling of
// the image's grid onto it (pixel corners onto pixel corners), and map_of returns CV_32F of that size.
cv::Mat AdaptedMap(const cv::Mat& image, const cv::Mat& map, const std::vector<cv::Matx33d>& homographies,
                   const std::function<cv::Mat(const cv::Mat&)>& map_of,
                   AdaptationBorder border = AdaptationBorder::kBlack, cv::Size warp_size = {});

}  // namespace superncn
