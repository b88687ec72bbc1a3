#include "importer/import_flags.h"

namespace superncn {

void AddImportFlags(CLI::App* app, ImportOptions* o) {
  app->add_option("--database_path", o->database_path, "COLMAP database (created when missing)")
      ->required()
      ->group("Input");
  app->add_option("--image_path", o->image_path, "Image folder")->required()->group("Input");
  app->add_option("--image_list_path", o->image_list_path, "Only these images (one name per line)")->group("Input");
  app->add_flag("--overwrite", o->overwrite, "Replace keypoints and matches already in the database")->group("Input");

  const std::string cameras = "Cameras";
  app->add_option("--camera_model", o->camera.camera_model, "COLMAP camera model of new cameras")
      ->capture_default_str()
      ->group(cameras);
  app->add_option("--single_camera", o->camera.single_camera, "One camera for all new images (0|1)")->group(cameras);
  app->add_option("--camera_params", o->camera.camera_params, "Intrinsics, comma separated, in the model's order")
      ->group(cameras);
  app->add_option("--default_focal_length_factor", o->camera.default_focal_length_factor,
                  "Focal = factor x max(w, h) without EXIF")
      ->capture_default_str()
      ->group(cameras);

  const std::string colmap = "Verification and mapping";
  app->add_flag("--skip_verification", o->skip_verification, "Do not run COLMAP's geometric verification")
      ->group(colmap);
  app->add_option("--max_error", o->verification.max_error, "RANSAC threshold in pixels")
      ->capture_default_str()
      ->group(colmap);
  app->add_option("--min_num_inliers", o->verification.min_num_inliers, "Minimum inliers of a verified pair")
      ->capture_default_str()
      ->group(colmap);
  app->add_flag("--reconstruct", o->reconstruct, "Run colmap mapper after verification")->group(colmap);
  app->add_option("--register_into", o->register_into,
                  "Localisation: register the new images into this model (image_registrator, bundle_adjuster)")
      ->group(colmap);
  app->add_option("--output_path", o->output_path, "Model output folder (with --reconstruct or --register_into)")
      ->group(colmap);
  app->add_option("--colmap_threads", o->colmap_threads,
                  "Threads of COLMAP's verification and mapper (1: reproducible results; -1: all cores)")
      ->capture_default_str()
      ->group(colmap);
  app->add_option("--colmap_path", o->colmap_path, "colmap binary (default: from PATH)")->group(colmap);

  const std::string advanced = "Advanced";
  app->add_option("--image_batch_size", o->image_batch_size, "Images per committed transaction")
      ->capture_default_str()
      ->group(advanced);
  app->add_option("--pair_batch_size", o->pair_batch_size, "Pairs per committed transaction")
      ->capture_default_str()
      ->group(advanced);
}

}  // namespace superncn
