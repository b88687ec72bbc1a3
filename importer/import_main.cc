// superncn_import: brings externally produced features and matches into a COLMAP database.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "importer/importer.h"

namespace superncn {

int RunImportCommand(int argc, char** argv) {
  ImportOptions o;
  CLI::App app{"Import external keypoints and matches into a COLMAP database, then run COLMAP's verification."};
  app.add_option("--database_path", o.database_path, "COLMAP database (created when missing)")->required();
  app.add_option("--image_path", o.image_path, "Image folder")->required();
  app.add_option("--image_list_path", o.image_list_path, "Only these images (one name per line)");
  app.add_option("--format", o.format, "colmap_text | hloc_h5")->capture_default_str();
  app.add_option("--keypoints_dir", o.keypoints_dir, "colmap_text: folder of <image name>.txt keypoint files");
  app.add_option("--features_path", o.features_path, "hloc_h5: features.h5");
  app.add_option("--matches_path", o.matches_path, "colmap_text: match list; hloc_h5: matches.h5")->required();
  app.add_flag("--skip_verification", o.skip_verification, "Do not run COLMAP's geometric verification");
  app.add_flag("--overwrite", o.overwrite, "Replace keypoints and matches already in the database");
  app.add_flag("--reconstruct", o.reconstruct, "Run colmap mapper after verification");
  app.add_option("--output_path", o.output_path, "Mapper output folder (with --reconstruct)");
  app.add_option("--image_batch_size", o.image_batch_size, "Images per committed transaction")->capture_default_str();
  app.add_option("--pair_batch_size", o.pair_batch_size, "Pairs per committed transaction")->capture_default_str();
  app.add_option("--camera_model", o.camera.camera_model, "COLMAP camera model of new cameras")->capture_default_str();
  app.add_option("--single_camera", o.camera.single_camera, "One camera for all new images (0|1)");
  app.add_option("--camera_params", o.camera.camera_params, "Intrinsics, comma separated, in the model's order");
  app.add_option("--default_focal_length_factor", o.camera.default_focal_length_factor,
                 "Focal = factor x max(w, h) without EXIF")->capture_default_str();
  app.add_option("--colmap_path", o.colmap_path, "colmap binary (default: from PATH)");
  app.add_option("--max_error", o.verification.max_error, "RANSAC threshold in pixels")->capture_default_str();
  app.add_option("--min_num_inliers", o.verification.min_num_inliers, "Minimum inliers")->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    const ImportSummary summary = RunImport(o);
    std::cout << summary.ToString();
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return EXIT_FAILURE;
  }
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunImportCommand(argc, argv); }
