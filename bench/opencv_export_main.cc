// superncn_opencv_features: classical OpenCV features and matches written in an import format.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "bench/opencv_export.h"
#include "util/choice_flag.h"
#include "util/command_main.h"

namespace superncn {

int RunOpenCVExportCommand(int argc, char** argv) {
  OpenCVExportOptions o;
  std::string method = "sift";
  CLI::App app{"Compute OpenCV features + matches for an image folder and write them for superncn_import."};
  app.add_option("--image_path", o.image_path, "Image folder")->required();
  app.add_option("--output_dir", o.output_dir, "Output folder")->required();
  AddChoiceFlag(&app, "--format", &o.format, ImportFormatChoices(), "Import format");
  AddChoiceFlag(&app, "--pairing", &o.pairing, ImagePairingChoices(), "Pairs (not retrieval)");
  app.add_option("--sequential_overlap", o.sequential_overlap, "Neighbours for sequential pairing")
      ->capture_default_str();
  app.add_option("--max_image_size", o.max_image_size, "Resize long side before detection (0 = no)")
      ->capture_default_str();
  app.add_option("--method", method, "sift | akaze | orb_gms")->capture_default_str();
  app.add_option("--max_keypoints", o.features.max_keypoints, "Keypoints per image (0 = method default)");
  app.add_option("--ratio", o.features.ratio, "Lowe ratio")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  o.features.method = ClassicalMethodFromName(method);
  const auto s = RunOpenCVExport(o);
  std::cout << "exported " << s.num_images << " images, " << s.num_pairs << " pairs, " << s.num_matches
            << " matches to " << o.output_dir << "\n";
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunOpenCVExportCommand); }
