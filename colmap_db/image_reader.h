// Adds images to a database the way COLMAP's ImageReader does: camera model, single_camera, camera_params,
// focal length from EXIF when present (else 1.2 x max(width, height) with prior_focal_length 0).
//
// Planning (PlanImages) reads and validates everything and writes nothing; WritePlannedImages writes the rows of a
// plan inside the caller's transaction.
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "colmap_db/database.h"
#include "colmap_db/types.h"

namespace superncn {

struct ImageReaderOptions {
  // COLMAP camera model name of new cameras.
  std::string camera_model = "SIMPLE_RADIAL";
  // One camera shared by all new images (they must then have one size).
  bool single_camera = false;
  // Comma-separated intrinsics in the model's order; empty: EXIF focal length or the default factor.
  std::string camera_params;
  // Focal length = factor x max(width, height) when neither camera_params nor EXIF give one.
  double default_focal_length_factor = 1.2;

  // Throws std::invalid_argument naming the offending field.
  void Check() const;
};

// What the image file says about itself.
struct ImageFileInfo {
  std::string name;  // relative to the image root, '/' separated
  std::string path;  // full path
  int width = 0;
  int height = 0;
  std::optional<double> exif_focal_px;  // focal length in pixels from EXIF
  int exif_orientation = 1;             // EXIF orientation tag (1-8; 1 when absent)
};

// Reads the size (no EXIF rotation, as COLMAP) and EXIF focal length; throws ImageDataError naming the file when it
// cannot.
ImageFileInfo ReadImageFileInfo(const std::string& image_root, const std::string& name);
// The EXIF orientation tag (1-8) of an image file; 1 when it has none or another value.
int ReadExifOrientation(const std::string& path);
// Focal length in pixels from the EXIF tags of a JPEG (35 mm equivalent, or focal length and focal-plane resolution).
std::optional<double> ReadExifFocalLengthPx(const std::string& path, int width, int height);

struct PlannedImage {
  ImageFileInfo file;
  image_t existing_image_id = -1;    // >= 0 when the database already has the image
  camera_t existing_camera_id = -1;  // camera to use when it exists already
  int new_camera_index = -1;         // index into ImagePlan::new_cameras otherwise
};

struct ImagePlan {
  std::vector<Camera> new_cameras;
  std::vector<PlannedImage> images;
};

// Validates `files` against the database (nullptr: a database still to be created) and the options: an image already
// in the database must have the same size (and the same camera model and parameters when the user gave them), else a
// DatabaseError names both.
ImagePlan PlanImages(const Database* database, const ImageReaderOptions& options,
                     const std::vector<ImageFileInfo>& files);

// Writes the cameras (once) and the image rows of plan.images[begin, end) that are new; returns the image id of
// every image in that range. Call inside a transaction; `written_camera_ids` keeps the ids of cameras already
// written by earlier calls (size of plan.new_cameras, -1 = not written yet).
std::vector<image_t> WritePlannedImages(Database* database, const ImagePlan& plan, size_t begin, size_t end,
                                        std::vector<camera_t>* written_camera_ids);

// Writes every planned image (its camera once, new image rows) in committed batches of `batch_size` images; for
// image i, write_features(i, image_id) writes its features inside the same batch, so an image and its keypoints are
// committed together. Returns the image id by name; counts the new image rows in *images_added.
std::map<std::string, image_t> WritePlannedImagesInBatches(
    Database* database, const ImagePlan& plan, int batch_size,
    const std::function<void(size_t index, image_t image_id)>& write_features, int* images_added);

}  // namespace superncn
