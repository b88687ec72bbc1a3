#include "colmap_db/image_reader.h"

#include <libexif/exif-data.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>

#include "colmap_db/batched_transaction.h"
#include "colmap_db/image_integrity.h"

namespace superncn {
namespace fs = std::filesystem;
namespace {

std::vector<double> ParseParams(const std::string& text) {
  std::vector<double> params;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    while (used < item.size() && std::isspace(static_cast<unsigned char>(item[used]))) ++used;
    if (used != item.size() || item.empty())
      throw std::invalid_argument("camera_params: '" + item + "' is not a number");
    params.push_back(v);
  }
  return params;
}

std::optional<double> ReadExifNumber(ExifData* data, ExifTag tag) {
  ExifEntry* entry = exif_data_get_entry(data, tag);
  if (!entry || entry->components < 1) return std::nullopt;
  const ExifByteOrder order = exif_data_get_byte_order(data);
  if (entry->format == EXIF_FORMAT_RATIONAL) {
    const ExifRational r = exif_get_rational(entry->data, order);
    if (r.denominator == 0) return std::nullopt;
    return static_cast<double>(r.numerator) / r.denominator;
  }
  if (entry->format == EXIF_FORMAT_SHORT) return static_cast<double>(exif_get_short(entry->data, order));
  if (entry->format == EXIF_FORMAT_LONG) return static_cast<double>(exif_get_long(entry->data, order));
  return std::nullopt;
}

}  // namespace

void ImageReaderOptions::Check() const {
  CameraModelFromName(camera_model);  // throws for unknown names
  if (!(default_focal_length_factor > 0)) {
    throw std::invalid_argument("ImageReaderOptions::default_focal_length_factor = " +
                                std::to_string(default_focal_length_factor) + " must be > 0");
  }
  if (!camera_params.empty()) {
    const auto params = ParseParams(camera_params);
    const CameraModel model = CameraModelFromName(camera_model);
    if (static_cast<int>(params.size()) != CameraModelNumParams(model)) {
      throw std::invalid_argument("camera_params has " + std::to_string(params.size()) + " values, camera model " +
                                  camera_model + " needs " + std::to_string(CameraModelNumParams(model)));
    }
    for (size_t i = 0; i < params.size(); ++i) {
      if (!std::isfinite(params[i])) {
        throw std::invalid_argument("camera_params: value " + std::to_string(i + 1) + " is not finite");
      }
    }
    const int num_focal = CameraModelNumFocalParams(model);
    for (int i = 0; i < num_focal; ++i) {
      if (!(params[i] > 0)) {
        throw std::invalid_argument("camera_params: focal length " + std::to_string(params[i]) + " of camera model " +
                                    camera_model + " must be > 0");
      }
    }
    if (params[num_focal] < 0 || params[num_focal + 1] < 0) {
      throw std::invalid_argument("camera_params: the principal point (" + std::to_string(params[num_focal]) + ", " +
                                  std::to_string(params[num_focal + 1]) + ") must lie in the image (>= 0)");
    }
  }
}

int ReadExifOrientation(const std::string& path) {
  ExifData* data = exif_data_new_from_file(path.c_str());
  if (!data) return 1;
  const auto value = ReadExifNumber(data, EXIF_TAG_ORIENTATION);
  exif_data_unref(data);
  return value && *value >= 1 && *value <= 8 ? static_cast<int>(*value) : 1;
}

std::optional<double> ReadExifFocalLengthPx(const std::string& path, int width, int height) {
  ExifData* data = exif_data_new_from_file(path.c_str());
  if (!data) return std::nullopt;
  std::optional<double> focal_px;
  const double max_size = std::max(width, height);
  // 35 mm equivalent: f_px = f35 / 36 mm x max size (COLMAP divides by 35, the nominal film width: keep its rule).
  if (auto f35 = ReadExifNumber(data, EXIF_TAG_FOCAL_LENGTH_IN_35MM_FILM); f35 && *f35 > 0) {
    focal_px = *f35 / 35.0 * max_size;
  } else if (auto f_mm = ReadExifNumber(data, EXIF_TAG_FOCAL_LENGTH); f_mm && *f_mm > 0) {
    auto res = ReadExifNumber(data, EXIF_TAG_FOCAL_PLANE_X_RESOLUTION);
    auto unit = ReadExifNumber(data, EXIF_TAG_FOCAL_PLANE_RESOLUTION_UNIT);
    if (res && *res > 0) {
      // Resolution unit: 2 inch (default), 3 cm, 4 mm, 5 um.
      double mm_per_unit = 25.4;
      if (unit && *unit == 3) mm_per_unit = 10.0;
      if (unit && *unit == 4) mm_per_unit = 1.0;
      if (unit && *unit == 5) mm_per_unit = 1e-3;
      const double px = *f_mm * *res / mm_per_unit;
      // The resolution refers to the full sensor image; reject values implausible for this image size.
      if (px > 0.1 * max_size && px < 20 * max_size) focal_px = px;
    }
  }
  exif_data_unref(data);
  return focal_px;
}

ImageFileInfo ReadImageFileInfo(const std::string& image_root, const std::string& name) {
  // COLMAP stores the path under the image folder: a name that leaves it would be stored as no image of the folder.
  const fs::path relative(name);
  const bool leaves_folder =
      std::any_of(relative.begin(), relative.end(), [](const fs::path& part) { return part == ".."; });
  if (relative.is_absolute() || leaves_folder) {
    throw std::invalid_argument("image name '" + name + "' is not a name inside the image folder " + image_root +
                                " (absolute, or with '..')");
  }
  ImageFileInfo info;
  info.name = name;
  info.path = (fs::path(image_root) / name).string();
  if (!fs::is_regular_file(info.path)) throw ImageDataError(info.path + ": image file does not exist");
  // COLMAP does not apply the EXIF orientation: neither may we, or sizes and keypoints would disagree.
  const cv::Mat image = DecodeImage(info.path, ImageColour::kGray);
  if (const auto problem = JpegDataProblem(info.path)) {
    throw std::invalid_argument(info.path + ": corrupt or truncated JPEG (" + *problem +
                                "); repair or remove it, or leave it out with --image_list_path");
  }
  info.width = image.cols;
  info.height = image.rows;
  info.exif_focal_px = ReadExifFocalLengthPx(info.path, info.width, info.height);
  info.exif_orientation = ReadExifOrientation(info.path);
  return info;
}

namespace {

// Check() bounded the user's principal point below; each image bounds it above.
void CheckPrincipalPointInside(const std::vector<double>& user_params, int num_focal, const ImageFileInfo& file) {
  if (user_params[num_focal] > file.width || user_params[num_focal + 1] > file.height) {
    throw std::invalid_argument("camera_params: the principal point (" + std::to_string(user_params[num_focal]) + ", " +
                                std::to_string(user_params[num_focal + 1]) + ") lies outside " + file.path + " (" +
                                std::to_string(file.width) + "x" + std::to_string(file.height) + ")");
  }
}

// An image already in the database keeps its camera: which must exist, have the file's size, and (when the user
// gave intrinsics) the user's model and parameters.
void CheckExistingImage(const Database& database, const Camera* camera, const Image& existing,
                        const ImageFileInfo& file, const ImageReaderOptions& options, CameraModel model,
                        const std::vector<double>& user_params) {
  if (!camera) {
    throw DatabaseError(database.path() + ": image '" + file.name + "' refers to missing camera " +
                        std::to_string(existing.camera_id));
  }
  if (camera->width != file.width || camera->height != file.height) {
    throw DatabaseError(database.path() + ": image '" + file.name + "' is in the database with camera " +
                        std::to_string(camera->camera_id) + " of size " + std::to_string(camera->width) + "x" +
                        std::to_string(camera->height) + ", but " + file.path + " is " + std::to_string(file.width) +
                        "x" + std::to_string(file.height));
  }
  if (!user_params.empty() && (camera->model != model || camera->params != user_params)) {
    throw DatabaseError(database.path() + ": image '" + file.name + "' is in the database with camera " +
                        std::to_string(camera->camera_id) + " (" + CameraModelName(camera->model) +
                        "), which differs from --camera_model " + options.camera_model + " --camera_params " +
                        options.camera_params);
  }
}

// A new image's own camera: the user's intrinsics, else a focal from EXIF, else the default factor x the long side.
Camera NewCamera(const ImageReaderOptions& options, CameraModel model, const std::vector<double>& user_params,
                 const ImageFileInfo& file) {
  Camera camera;
  camera.model = model;
  camera.width = file.width;
  camera.height = file.height;
  if (!user_params.empty()) {
    camera.params = user_params;
    camera.prior_focal_length = true;
  } else if (file.exif_focal_px) {
    camera.params = DefaultCameraParams(model, *file.exif_focal_px, file.width, file.height);
    camera.prior_focal_length = true;
  } else {
    const double focal = options.default_focal_length_factor * std::max(file.width, file.height);
    camera.params = DefaultCameraParams(model, focal, file.width, file.height);
    camera.prior_focal_length = false;
  }
  return camera;
}

}  // namespace

ImagePlan PlanImages(const Database* database, const ImageReaderOptions& options,
                     const std::vector<ImageFileInfo>& files) {
  options.Check();
  const CameraModel model = CameraModelFromName(options.camera_model);
  const std::vector<double> user_params =
      options.camera_params.empty() ? std::vector<double>{} : ParseParams(options.camera_params);
  const auto cameras = database ? database->ReadAllCameras() : std::vector<Camera>{};
  auto find_image = [&](const std::string& name) -> std::optional<Image> {
    return database ? database->ReadImageWithName(name) : std::nullopt;
  };
  auto find_camera = [&](camera_t id) -> const Camera* {
    for (const auto& c : cameras) {
      if (c.camera_id == id) return &c;
    }
    return nullptr;
  };

  // single_camera on a rerun: the new images share the camera of the listed images that are already in.
  camera_t shared_existing_camera = -1;
  if (options.single_camera) {
    for (const auto& file : files) {
      if (const auto existing = find_image(file.name)) {
        shared_existing_camera = existing->camera_id;
        break;
      }
    }
  }

  ImagePlan plan;
  const int num_focal = CameraModelNumFocalParams(model);
  for (const auto& file : files) {
    if (!user_params.empty()) CheckPrincipalPointInside(user_params, num_focal, file);
    PlannedImage planned;
    planned.file = file;
    if (const auto existing = find_image(file.name)) {
      CheckExistingImage(*database, find_camera(existing->camera_id), *existing, file, options, model, user_params);
      planned.existing_image_id = existing->image_id;
      planned.existing_camera_id = existing->camera_id;
      plan.images.push_back(std::move(planned));
      continue;
    }
    if (shared_existing_camera >= 0) {
      const Camera* shared = find_camera(shared_existing_camera);
      if (shared->width != file.width || shared->height != file.height) {
        throw std::invalid_argument(file.path + ": single_camera needs one image size, but this image is " +
                                    std::to_string(file.width) + "x" + std::to_string(file.height) + " and camera " +
                                    std::to_string(shared->camera_id) + " is " + std::to_string(shared->width) + "x" +
                                    std::to_string(shared->height));
      }
      planned.existing_camera_id = shared_existing_camera;
      plan.images.push_back(std::move(planned));
      continue;
    }
    if (options.single_camera && !plan.new_cameras.empty()) {
      const Camera& shared = plan.new_cameras.front();
      if (shared.width != file.width || shared.height != file.height) {
        throw std::invalid_argument(file.path + ": single_camera needs one image size, but this image is " +
                                    std::to_string(file.width) + "x" + std::to_string(file.height) +
                                    " and the first is " + std::to_string(shared.width) + "x" +
                                    std::to_string(shared.height));
      }
      planned.new_camera_index = 0;
      plan.images.push_back(std::move(planned));
      continue;
    }
    planned.new_camera_index = static_cast<int>(plan.new_cameras.size());
    plan.new_cameras.push_back(NewCamera(options, model, user_params, file));
    plan.images.push_back(std::move(planned));
  }
  return plan;
}

std::vector<image_t> WritePlannedImages(Database* database, const ImagePlan& plan, size_t begin, size_t end,
                                        std::vector<camera_t>* written_camera_ids) {
  written_camera_ids->resize(plan.new_cameras.size(), -1);
  std::vector<image_t> ids;
  for (size_t i = begin; i < end; ++i) {
    const PlannedImage& p = plan.images[i];
    if (p.existing_image_id >= 0) {
      ids.push_back(p.existing_image_id);
      continue;
    }
    if (p.existing_camera_id >= 0) {
      ids.push_back(database->WriteImage(Image{-1, p.file.name, p.existing_camera_id}));
      continue;
    }
    camera_t& camera_id = (*written_camera_ids)[p.new_camera_index];
    if (camera_id < 0) camera_id = database->WriteCamera(plan.new_cameras[p.new_camera_index]);
    ids.push_back(database->WriteImage(Image{-1, p.file.name, camera_id}));
  }
  return ids;
}

std::map<std::string, image_t> WritePlannedImagesInBatches(
    Database* database, const ImagePlan& plan, int batch_size,
    const std::function<void(size_t index, image_t image_id)>& write_features, int* images_added) {
  std::map<std::string, image_t> ids;
  std::vector<camera_t> written_cameras;
  BatchedTransaction batch(database, batch_size);
  for (size_t i = 0; i < plan.images.size(); ++i) {
    const PlannedImage& p = plan.images[i];
    const image_t id = WritePlannedImages(database, plan, i, i + 1, &written_cameras).front();
    ids[p.file.name] = id;
    if (p.existing_image_id < 0) ++*images_added;
    write_features(i, id);
    batch.Step();
  }
  batch.Finish();
  return ids;
}

}  // namespace superncn
