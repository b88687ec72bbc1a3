#include "colmap_plugin/feature_files.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <sstream>

#include "formats/h5_file.h"
#include "formats/hloc_h5_format.h"
#include "matcher/sift_features.h"
#include "util/files.h"

namespace superncn {
namespace {

constexpr const char* kFeaturesFormat = "superncn features 1";
constexpr const char* kMatchesFormat = "superncn matches 1";
constexpr const char* kComplete = "superncn_complete";
// hloc's `descriptors` describe every keypoint; with SIFT's keypoints in the list the network's describe the first N
// only, so they take their own name there (hloc's readers then see keypoints and matches, no descriptors).
constexpr const char* kNetworkDescriptors = "superncn_merge_descriptors";
constexpr const char* kMaskAttribute = "superncn_mask";
constexpr const char* kRefinementFeatures = "superncn_refinement_features";
constexpr const char* kRefinementStride = "superncn_refinement_stride";
constexpr const char* kRefinementPatches = "superncn_refinement_patches";
constexpr const char* kPatchOrigins = "superncn_refinement_patch_origins";
constexpr const char* kPatchMaxShift = "superncn_refinement_patch_max_shift";
constexpr const char* kMovedKeypoints = "superncn_moved_keypoints";
constexpr const char* kMovedFeatures = "superncn_moved_features";

// The first line where two stamps differ, as "expected / found".
std::string FirstDifference(const std::string& want, const std::string& have) {
  std::istringstream a(want), b(have);
  std::string la, lb;
  while (true) {
    const bool ga = static_cast<bool>(std::getline(a, la)), gb = static_cast<bool>(std::getline(b, lb));
    if (!ga && !gb) return "";
    if (!ga) la = "(nothing)";
    if (!gb) lb = "(nothing)";
    if (la != lb) return "this run has '" + la + "', the file '" + lb + "'";
  }
}

// A new stamped file, built beside its name and linked into place with its stamp: a run killed while creating it
// leaves no file, which a rerun creates, never one without a stamp, which it would refuse.
h5::Handle CreateStamped(const std::string& path, const char* format, const FileStamp& stamp) {
  const std::string creating = CreatingPathOf(path);
  std::remove(creating.c_str());  // left by a killed run; the caller holds the file's writer lock
  {
    const h5::Handle file = h5::CreateFile(creating);
    h5::WriteStringAttribute(file.get(), "superncn_format", format);
    h5::WriteStringAttribute(file.get(), "superncn_model", stamp.model);
    h5::WriteStringAttribute(file.get(), "superncn_options", stamp.options);
    if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) {
      std::remove(creating.c_str());
      throw InputFileError(path + ": cannot create (disk full?)");
    }
  }
  if (const int error = LinkWholeFileIntoPlace(creating, path)) {
    throw InputFileError(path + ": cannot create: " + std::strerror(error));
  }
  return h5::OpenFile(path, /*writable=*/true);
}

// A stamped file for writing an entry: the existing one (its stamp checked when it was opened), or a new one.
h5::Handle OpenForWrite(const std::string& path, const char* format, const FileStamp& stamp) {
  return std::filesystem::exists(path) ? h5::OpenFile(path, /*writable=*/true) : CreateStamped(path, format, stamp);
}

// Opens a stamped file, which must carry `format` and `stamp`; a missing one is created at its first write
// (writable) or refused.
h5::Handle OpenStamped(const std::string& path, const char* format, const FileStamp& stamp, bool writable) {
  if (!std::filesystem::exists(path)) {
    if (!writable) throw InputFileError(path + ": no such file (run the earlier stage first)");
    return h5::Handle(H5I_INVALID_HID, nullptr);
  }
  h5::Handle file = h5::OpenFile(path, writable);
  const std::string found = h5::ReadStringAttribute(file.get(), "superncn_format");
  if (found != format) {
    throw InputFileError(path + ": not a file of '" + std::string(format) + "' (found '" + found +
                         "': another tool's file, or an older layout); pass another path");
  }
  const std::string model = h5::ReadStringAttribute(file.get(), "superncn_model");
  if (model != stamp.model) {
    throw InputFileError(path + ": made by another model ('" + model + "'; this run: '" + stamp.model +
                         "'); pass another path or delete the file");
  }
  const std::string options = h5::ReadStringAttribute(file.get(), "superncn_options");
  if (options != stamp.options) {
    throw InputFileError(path + ": made with other options (" + FirstDifference(stamp.options, options) +
                         "); pass another path or delete the file");
  }
  return file;
}

bool IsComplete(hid_t group) { return H5Aexists(group, kComplete) > 0; }

void MarkComplete(hid_t group) { h5::WriteStringAttribute(group, kComplete, "1"); }

// Writes one entry whole: its group `key` in the file at `path` (created with its stamp when missing), the datasets
// `write` puts there, its completion mark, then a flush. An entry without the mark is a killed run's (WalkEntries).
void WriteCompleteEntry(const std::string& path, const char* format, const FileStamp& stamp, const std::string& key,
                        const std::function<void(hid_t group)>& write) {
  const h5::Handle file = OpenForWrite(path, format, stamp);
  {
    const h5::Handle g = h5::OpenOrCreateGroups(file.get(), key);
    write(g.get());
    MarkComplete(g.get());
  }
  if (H5Fflush(file.get(), H5F_SCOPE_GLOBAL) < 0) throw InputFileError(path + ": cannot flush (disk full?)");
}

// Walks the groups under `group`: complete ones are reported (with their path) and not entered; unfinished ones
// (datasets but no mark: a run killed while writing them) and empty ones are deleted when `writable`.
void WalkEntries(hid_t group, const std::string& prefix, bool writable, h5::VisitedGroups* visited,
                 const std::function<void(const std::string&)>& on_complete) {
  visited->Enter(group);
  for (const auto& child : h5::ChildNames(group)) {
    if (!h5::IsGroup(group, child)) continue;
    const std::string name = prefix.empty() ? child : prefix + "/" + child;
    bool remove = false;
    {
      const h5::Handle g(H5Gopen2(group, child.c_str(), H5P_DEFAULT), H5Gclose);
      if (!g.ok()) throw InputFileError(h5::ChildPath(group, child) + ": cannot be opened (a damaged file)");
      if (IsComplete(g.get())) {
        on_complete(name);
        continue;
      }
      const std::vector<std::string> children = h5::ChildNames(g.get());
      bool has_dataset = false;
      for (const auto& c : children) has_dataset |= !h5::IsGroup(g.get(), c);
      if (!has_dataset) WalkEntries(g.get(), name, writable, visited, on_complete);
      remove = has_dataset || children.empty();
    }
    if (remove && writable) H5Ldelete(group, child.c_str(), H5P_DEFAULT);
  }
}

}  // namespace

FileStamp ReadFileStamp(const std::string& path) {
  h5::SilenceErrors silence;
  const h5::Handle file = h5::OpenFile(path, /*writable=*/false);
  if (h5::ReadStringAttribute(file.get(), "superncn_format").empty())
    throw InputFileError(path + ": no SuperNCN stamp");
  return {h5::ReadStringAttribute(file.get(), "superncn_model"),
          h5::ReadStringAttribute(file.get(), "superncn_options")};
}

FeaturesFile::FeaturesFile(std::string path, FileStamp stamp, bool writable)
    : path_(std::move(path)), stamp_(std::move(stamp)) {
  h5::SilenceErrors silence;
  const h5::Handle file = OpenStamped(path_, kFeaturesFormat, stamp_, writable);
  if (!file.ok()) return;  // created at the first write
  h5::VisitedGroups visited;
  WalkEntries(file.get(), "", writable, &visited, [&](const std::string& name) { names_.insert(name); });
}

namespace {

// The datasets of an entry's keypoints: hloc's keypoints (pixel centres at integers) and scores, the image and network
// sizes, the network's positions and cells.
void WriteKeypointDatasets(hid_t g, const FeatureArrays& f) {
  const hsize_t n_all = f.scores.size(), n = f.cell.size();
  std::vector<float> hloc_xy = f.keypoints;
  for (float& v : hloc_xy) v -= 0.5f;
  h5::WriteDataset(g, "keypoints", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {n_all, 2}, hloc_xy.data());
  h5::WriteDataset(g, "scores", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {n_all}, f.scores.data());
  const int64_t size[2] = {f.transform.original_width, f.transform.original_height};
  h5::WriteDataset(g, "image_size", H5T_STD_I64LE, H5T_NATIVE_INT64, {2}, size);
  const int64_t net_size[2] = {f.transform.net_width, f.transform.net_height};
  h5::WriteDataset(g, "superncn_network_size", H5T_STD_I64LE, H5T_NATIVE_INT64, {2}, net_size);
  h5::WriteDataset(g, "superncn_network_xy", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {n, 2}, f.network_xy.data());
  h5::WriteDataset(g, "superncn_cells", H5T_STD_I32LE, H5T_NATIVE_INT32, {n}, f.cell.data());
}

void ReadKeypointDatasets(hid_t g, const std::string& where, FeatureArrays* f) {
  std::vector<hsize_t> dims;
  f->keypoints = h5::ReadDataset<float>(g, "keypoints", H5T_NATIVE_FLOAT, where, &dims);
  for (float& v : f->keypoints) v += 0.5f;
  f->scores = h5::ReadDataset<float>(g, "scores", H5T_NATIVE_FLOAT, where, &dims);
  const auto size = h5::ReadDataset<int64_t>(g, "image_size", H5T_NATIVE_INT64, where, &dims);
  const auto net_size = h5::ReadDataset<int64_t>(g, "superncn_network_size", H5T_NATIVE_INT64, where, &dims);
  if (size.size() != 2 || net_size.size() != 2) throw InputFileError(where + ": image sizes must hold (w, h)");
  f->transform = {static_cast<int>(size[0]), static_cast<int>(size[1]), static_cast<int>(net_size[0]),
                  static_cast<int>(net_size[1])};
  f->network_xy = h5::ReadDataset<float>(g, "superncn_network_xy", H5T_NATIVE_FLOAT, where, &dims);
  f->cell = h5::ReadDataset<int32_t>(g, "superncn_cells", H5T_NATIVE_INT32, where, &dims);
}

}  // namespace

void FeaturesFile::Write(const std::string& name, const FeatureArrays& f, const std::string& mask,
                         const KeypointFeatures& keypoint_features, const KeypointPatches& patches) {
  h5::SilenceErrors silence;
  f.Check(path_ + ":/" + name);
  keypoint_features.Check(path_ + ":/" + name, f.cell.size());
  patches.Check(path_ + ":/" + name, f.cell.size());
  if (!patches.empty() && (keypoint_features.empty() || patches.stride != keypoint_features.stride ||
                           patches.map_width * patches.stride != f.transform.net_width ||
                           patches.map_height * patches.stride != f.transform.net_height)) {
    throw std::invalid_argument(path_ + ":/" + name +
                                ": keypoint windows need the keypoint features of their stride and map");
  }
  if (Contains(name)) throw InputFileError(path_ + ":/" + name + ": already written");
  WriteCompleteEntry(path_, kFeaturesFormat, stamp_, name, [&](hid_t g) {
    const hsize_t n_all = f.scores.size(), n = f.cell.size();
    WriteKeypointDatasets(g, f);
    if (n_all > n) {
      h5::WriteDataset(g, "superncn_sift_descriptors", H5T_STD_U8LE, H5T_NATIVE_UINT8,
                       {n_all - n, static_cast<hsize_t>(kSiftDimension)}, f.sift_descriptors.data());
    }
    std::vector<float> transposed(f.merge_descriptors.size());  // hloc: [D, N]
    const size_t d = f.merge_dim;
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = 0; j < d; ++j) transposed[j * n + i] = f.merge_descriptors[i * d + j];
    }
    // Half-precision descriptors (DescriptorPrecision::kFloat16) take half the bytes, losslessly.
    h5::WriteFloatDataset(g, n_all > n ? kNetworkDescriptors : "descriptors", {d, n}, transposed);
    h5::WriteFloatDataset(
        g, "superncn_descriptors_16",
        {static_cast<hsize_t>(f.descriptor_channels), static_cast<hsize_t>(f.cells_h), static_cast<hsize_t>(f.cells_w)},
        f.descriptors_16);
    if (!keypoint_features.empty()) {
      h5::WriteDataset(g, kRefinementFeatures, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                       {n, static_cast<hsize_t>(keypoint_features.channels)}, keypoint_features.values.data());
      const int64_t stride = keypoint_features.stride;
      h5::WriteDataset(g, kRefinementStride, H5T_STD_I64LE, H5T_NATIVE_INT64, {1}, &stride);
    }
    if (!patches.empty()) {
      const h5::Handle half = h5::HalfFloatType();
      h5::WriteDataset(g, kRefinementPatches, half.get(), half.get(),
                       {n, static_cast<hsize_t>(patches.window_height), static_cast<hsize_t>(patches.window_width),
                        static_cast<hsize_t>(patches.channels)},
                       patches.half_values.data());
      h5::WriteDataset(g, kPatchOrigins, H5T_STD_I32LE, H5T_NATIVE_INT32, {n, 2}, patches.origins.data());
      h5::WriteDataset(g, kPatchMaxShift, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {1}, &patches.max_shift);
    }
    if (!mask.empty()) h5::WriteStringAttribute(g, kMaskAttribute, mask);
  });
  names_.insert(name);
}

void FeaturesFile::WriteKeypoints(const std::string& name, const FeatureArrays& f, const MovedKeypointFeatures& moved) {
  h5::SilenceErrors silence;
  f.CheckKeypoints(path_ + ":/" + name);
  moved.Check(path_ + ":/" + name, f.cell.size());
  if (Contains(name)) throw InputFileError(path_ + ":/" + name + ": already written");
  WriteCompleteEntry(path_, kFeaturesFormat, stamp_, name, [&](hid_t g) {
    WriteKeypointDatasets(g, f);
    if (!moved.recorded()) return;
    const int64_t stride = moved.stride;
    h5::WriteDataset(g, kRefinementStride, H5T_STD_I64LE, H5T_NATIVE_INT64, {1}, &stride);
    if (moved.keypoints.empty()) return;
    const std::vector<int64_t> keypoints(moved.keypoints.begin(), moved.keypoints.end());
    const auto m = static_cast<hsize_t>(keypoints.size());
    h5::WriteDataset(g, kMovedKeypoints, H5T_STD_I64LE, H5T_NATIVE_INT64, {m}, keypoints.data());
    h5::WriteDataset(g, kMovedFeatures, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {m, static_cast<hsize_t>(moved.channels)},
                     moved.values.data());
  });
  names_.insert(name);
}

namespace {

// Opens `name`'s group of a features file and returns read(group, where).
template <typename Read>
auto ReadImageGroup(const std::string& path, bool contains, const std::string& name, Read read) {
  h5::SilenceErrors silence;
  const std::string where = path + ":/" + name;
  if (!contains) throw InputFileError(where + ": no features for this image");
  const h5::Handle file = h5::OpenFile(path, /*writable=*/false);
  const h5::Handle g = h5::OpenGroup(file.get(), name);
  if (!g.ok()) throw InputFileError(where + ": group missing (file changed since it was opened?)");
  return read(g.get(), where);
}

// `sampled` (KeypointFeatures or MovedKeypointFeatures) checked against the group's network keypoints; throws
// InputFileError naming `where` when they do not fit.
template <typename Sampled>
void CheckAgainstEntry(hid_t g, const std::string& where, const Sampled& sampled) {
  std::vector<hsize_t> dims;
  const auto num_keypoints = h5::ReadDataset<int32_t>(g, "superncn_cells", H5T_NATIVE_INT32, where, &dims).size();
  try {
    sampled.Check(where, num_keypoints);
  } catch (const std::invalid_argument& e) {
    throw InputFileError(e.what());
  }
}

// The 1/16 descriptor map [C, H/16, W/16] of an image group; its shape in dims.
std::vector<float> ReadDescriptorMapOf(hid_t g, const std::string& where, std::vector<hsize_t>* dims) {
  std::vector<float> map = h5::ReadDataset<float>(g, "superncn_descriptors_16", H5T_NATIVE_FLOAT, where, dims);
  if (dims->size() != 3) throw InputFileError(where + "/superncn_descriptors_16: expected [C, H/16, W/16]");
  return map;
}

}  // namespace

FeatureArrays FeaturesFile::Read(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    FeatureArrays f;
    std::vector<hsize_t> dims;
    if (!h5::HasLink(g, "superncn_descriptors_16")) {
      throw InputFileError(where + ": holds the keypoints alone (a refined file's entry), not the features");
    }
    ReadKeypointDatasets(g, where, &f);
    const char* descriptors = h5::HasLink(g, kNetworkDescriptors) ? kNetworkDescriptors : "descriptors";
    const std::vector<float> transposed = h5::ReadDataset<float>(g, descriptors, H5T_NATIVE_FLOAT, where, &dims);
    if (dims.size() != 2 || dims[1] > f.scores.size()) {
      throw InputFileError(where + "/" + descriptors + ": expected [D, N] with N at most the " +
                           std::to_string(f.scores.size()) + " keypoints, got " + h5::ShapeString(dims));
    }
    const size_t d = dims[0], n = dims[1];
    f.merge_dim = static_cast<int>(d);
    f.merge_descriptors.resize(transposed.size());
    for (size_t i = 0; i < n; ++i) {
      for (size_t j = 0; j < d; ++j) f.merge_descriptors[i * d + j] = transposed[j * n + i];
    }
    if (h5::HasLink(g, "superncn_sift_descriptors")) {
      f.sift_descriptors = h5::ReadDataset<uint8_t>(g, "superncn_sift_descriptors", H5T_NATIVE_UINT8, where, &dims);
      if (dims.size() != 2 || dims[1] != static_cast<hsize_t>(kSiftDimension)) {
        throw InputFileError(where + "/superncn_sift_descriptors: expected [M, 128], got " + h5::ShapeString(dims));
      }
    }
    f.descriptors_16 = ReadDescriptorMapOf(g, where, &dims);
    f.descriptor_channels = static_cast<int>(dims[0]);
    f.cells_h = static_cast<int>(dims[1]);
    f.cells_w = static_cast<int>(dims[2]);
    try {
      f.Check(where);
    } catch (const std::invalid_argument& e) {
      throw InputFileError(e.what());
    }
    return f;
  });
}

FeatureArrays FeaturesFile::ReadKeypoints(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    FeatureArrays f;
    ReadKeypointDatasets(g, where, &f);
    try {
      f.CheckKeypoints(where);
    } catch (const std::invalid_argument& e) {
      throw InputFileError(e.what());
    }
    return f;
  });
}

KeypointFeatures FeaturesFile::ReadKeypointFeatures(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    KeypointFeatures out;
    if (!h5::HasLink(g, kRefinementFeatures)) return out;
    std::vector<hsize_t> dims;
    const auto stride = h5::ReadDataset<int64_t>(g, kRefinementStride, H5T_NATIVE_INT64, where, &dims);
    out.values = h5::ReadDataset<float>(g, kRefinementFeatures, H5T_NATIVE_FLOAT, where, &dims);
    if (stride.size() != 1 || dims.size() != 2) {
      throw InputFileError(where + "/" + kRefinementFeatures + ": expected [N, C] and one stride, got " +
                           h5::ShapeString(dims));
    }
    out.stride = static_cast<int>(stride[0]);
    out.channels = static_cast<int>(dims[1]);
    CheckAgainstEntry(g, where, out);
    return out;
  });
}

KeypointPatches FeaturesFile::ReadKeypointPatches(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    KeypointPatches out;
    if (!h5::HasLink(g, kRefinementPatches)) return out;
    std::vector<hsize_t> dims;
    const auto stride = h5::ReadDataset<int64_t>(g, kRefinementStride, H5T_NATIVE_INT64, where, &dims);
    const auto max_shift = h5::ReadDataset<double>(g, kPatchMaxShift, H5T_NATIVE_DOUBLE, where, &dims);
    const auto net_size = h5::ReadDataset<int64_t>(g, "superncn_network_size", H5T_NATIVE_INT64, where, &dims);
    out.origins = h5::ReadDataset<int32_t>(g, kPatchOrigins, H5T_NATIVE_INT32, where, &dims);
    const h5::Handle half = h5::HalfFloatType();
    out.half_values = h5::ReadDataset<uint16_t>(g, kRefinementPatches, half.get(), where, &dims);
    if (stride.size() != 1 || max_shift.size() != 1 || net_size.size() != 2 || dims.size() != 4 || stride[0] < 1) {
      throw InputFileError(where + "/" + kRefinementPatches +
                           ": expected [N, h, w, C] with one stride and max_shift, got " + h5::ShapeString(dims));
    }
    out.stride = static_cast<int>(stride[0]);
    out.max_shift = max_shift[0];
    out.map_width = static_cast<int>(net_size[0] / stride[0]);
    out.map_height = static_cast<int>(net_size[1] / stride[0]);
    out.window_height = static_cast<int>(dims[1]);
    out.window_width = static_cast<int>(dims[2]);
    out.channels = static_cast<int>(dims[3]);
    CheckAgainstEntry(g, where, out);
    return out;
  });
}

MovedKeypointFeatures FeaturesFile::ReadMovedKeypointFeatures(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    MovedKeypointFeatures out;
    // A features file's entry holds the stride too, beside its keypoints' features: not a refined entry.
    if (!h5::HasLink(g, kRefinementStride) || h5::HasLink(g, kRefinementFeatures)) return out;
    std::vector<hsize_t> dims;
    const auto stride = h5::ReadDataset<int64_t>(g, kRefinementStride, H5T_NATIVE_INT64, where, &dims);
    if (stride.size() != 1) throw InputFileError(where + "/" + kRefinementStride + ": expected one stride");
    out.stride = static_cast<int>(stride[0]);
    if (h5::HasLink(g, kMovedKeypoints) || h5::HasLink(g, kMovedFeatures)) {
      const auto keypoints = h5::ReadDataset<int64_t>(g, kMovedKeypoints, H5T_NATIVE_INT64, where, &dims);
      out.values = h5::ReadDataset<float>(g, kMovedFeatures, H5T_NATIVE_FLOAT, where, &dims);
      if (dims.size() != 2 || dims[0] != keypoints.size()) {
        throw InputFileError(where + "/" + kMovedFeatures + ": expected [" + std::to_string(keypoints.size()) +
                             ", C], got " + h5::ShapeString(dims));
      }
      out.channels = static_cast<int>(dims[1]);
      for (const int64_t k : keypoints) {
        if (k < 0 || k > std::numeric_limits<uint32_t>::max()) {
          throw InputFileError(where + "/" + kMovedKeypoints + ": index " + std::to_string(k));
        }
        out.keypoints.push_back(static_cast<uint32_t>(k));
      }
    }
    CheckAgainstEntry(g, where, out);
    return out;
  });
}

FeaturesFile::Origin FeaturesFile::ReadOrigin(const std::string& name) const {
  return ReadImageGroup(path_, Contains(name), name, [](hid_t g, const std::string& where) {
    std::vector<hsize_t> dims;
    const auto size = h5::ReadDataset<int64_t>(g, "image_size", H5T_NATIVE_INT64, where, &dims);
    if (size.size() != 2) throw InputFileError(where + "/image_size: expected (w, h)");
    return Origin{static_cast<int>(size[0]), static_cast<int>(size[1]), h5::ReadStringAttribute(g, kMaskAttribute)};
  });
}

std::vector<float> FeaturesFile::ReadDescriptorMap(const std::string& name, std::vector<int>* dims) const {
  return ReadImageGroup(path_, Contains(name), name, [&](hid_t g, const std::string& where) {
    std::vector<hsize_t> shape;
    std::vector<float> map = ReadDescriptorMapOf(g, where, &shape);
    dims->assign(shape.begin(), shape.end());
    return map;
  });
}

MatchesFile::MatchesFile(std::string path, FileStamp stamp, bool writable)
    : path_(std::move(path)), stamp_(std::move(stamp)) {
  h5::SilenceErrors silence;
  const h5::Handle file = OpenStamped(path_, kMatchesFormat, stamp_, writable);
  if (!file.ok()) return;  // created at the first write
  h5::VisitedGroups visited;
  WalkEntries(file.get(), "", writable, &visited, [&](const std::string& key) { pair_keys_.insert(key); });
}

bool MatchesFile::Contains(const std::string& name0, const std::string& name1) const {
  return pair_keys_.count(HlocPairKey(name0, name1)) > 0 || pair_keys_.count(HlocPairKey(name1, name0)) > 0;
}

void MatchesFile::Write(const std::string& name0, const std::string& name1, int num_keypoints0,
                        const MatchedKeypoints& m) {
  h5::SilenceErrors silence;
  const std::string key = HlocPairKey(name0, name1);
  if (Contains(name0, name1)) throw InputFileError(path_ + ":/" + key + ": already written");
  std::vector<int32_t> matches0(num_keypoints0, -1);
  std::vector<float> scores0(num_keypoints0, 0.0f);
  for (size_t i = 0; i < m.matches.size(); ++i) {
    const auto [a, b] = m.matches[i];
    if (a >= matches0.size()) throw std::invalid_argument(path_ + ":/" + key + ": match index beyond the keypoints");
    matches0[a] = static_cast<int32_t>(b);
    scores0[a] = m.scores.empty() ? 1.0f : m.scores[i];
  }
  WriteCompleteEntry(path_, kMatchesFormat, stamp_, key, [&](hid_t g) {
    h5::WriteDataset(g, "matches0", H5T_STD_I32LE, H5T_NATIVE_INT32, {matches0.size()}, matches0.data());
    h5::WriteDataset(g, "matching_scores0", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {scores0.size()}, scores0.data());
  });
  pair_keys_.insert(key);
}

}  // namespace superncn
