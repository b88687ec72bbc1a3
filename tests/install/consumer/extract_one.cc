// Extracts one image with the installed model (found by DefaultWeightsPath beside this binary's install, or given)
// and prints the model and the keypoint count.
#include <cstdlib>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "matcher/superncn_matcher.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: extract_one IMAGE [WEIGHTS]\n";
    return EXIT_FAILURE;
  }
  try {
    const cv::Mat gray = cv::imread(argv[1], cv::IMREAD_GRAYSCALE);
    if (gray.empty()) throw std::runtime_error(std::string(argv[1]) + ": cannot decode image");
    superncn::SuperNCNMatcherOptions options;
    options.max_image_size = 320;
    const std::string weights = argc > 2 ? argv[2] : superncn::DefaultWeightsPath();
    superncn::SuperNCNMatcher matcher(options, weights, /*allow_untrained=*/false);
    const superncn::ExtractedFeatures features = matcher.Extract(gray);
    std::cout << "weights " << weights << "\nmodel " << matcher.ModelFingerprint() << "\nkeypoints "
              << features.num_keypoints() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}
