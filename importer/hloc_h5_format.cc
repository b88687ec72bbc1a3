#include "importer/hloc_h5_format.h"

#include <hdf5.h>

#include <algorithm>
#include <functional>
#include <map>

namespace superncn {
namespace {

// Closes an HDF5 handle on scope exit.
class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~H5Handle() {
    if (id_ >= 0) close_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  H5Handle(H5Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its error stack to stderr by default; we report our own messages instead.
struct SilenceHdf5 {
  SilenceHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};

std::string DashName(const std::string& name) {
  std::string out = name;
  std::replace(out.begin(), out.end(), '/', '-');
  return out;
}

// Reads a whole dataset converted to `mem_type`; returns its dimensions.
template <typename T>
std::vector<T> ReadDataset(hid_t parent, const std::string& name, hid_t mem_type, const std::string& where,
                           std::vector<hsize_t>* dims) {
  H5Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw ImportError(where + "/" + name + ": missing dataset");
  H5Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 4) throw ImportError(where + "/" + name + ": unreadable dataspace");
  dims->assign(rank, 0);
  H5Sget_simple_extent_dims(space.get(), dims->data(), nullptr);
  size_t n = 1;
  for (hsize_t d : *dims) n *= d;
  std::vector<T> values(n);
  if (n > 0 && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
    throw ImportError(where + "/" + name + ": cannot read (truncated file or unsupported type)");
  }
  return values;
}

bool HasLink(hid_t group, const std::string& name) { return H5Lexists(group, name.c_str(), H5P_DEFAULT) > 0; }

// The type class of a dataset (H5T_NO_CLASS when it cannot be opened).
H5T_class_t DatasetTypeClass(hid_t parent, const std::string& name) {
  H5Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return H5T_NO_CLASS;
  H5Handle type(H5Dget_type(ds.get()), H5Tclose);
  return type.ok() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
}

std::string ShapeString(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

std::vector<std::string> ChildNames(hid_t group) {
  std::vector<std::string> names;
  H5Literate(
      group, H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t, const char* name, const H5L_info_t*, void* out) -> herr_t {
        static_cast<std::vector<std::string>*>(out)->push_back(name);
        return 0;
      },
      &names);
  return names;
}

bool IsGroup(hid_t parent, const std::string& name) {
  H5O_info_t info;
  if (H5Oget_info_by_name2(parent, name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return false;
  return info.type == H5O_TYPE_GROUP;
}

H5Handle OpenFile(const std::string& path, unsigned flags) {
  return H5Handle(H5Fopen(path.c_str(), flags, H5P_DEFAULT), H5Fclose);
}

// Walks the image groups of features.h5 (a group holding a `keypoints` dataset is an image).
void CollectImages(hid_t group, const std::string& prefix, const std::string& file, ImportData* data) {
  for (const auto& child : ChildNames(group)) {
    if (!IsGroup(group, child)) continue;
    H5Handle g(H5Gopen2(group, child.c_str(), H5P_DEFAULT), H5Gclose);
    const std::string name = prefix.empty() ? child : prefix + "/" + child;
    if (!HasLink(g.get(), "keypoints")) {
      CollectImages(g.get(), name, file, data);
      continue;
    }
    const std::string where = file + ":/" + name;
    ImageFeatures f;
    f.source = where;
    std::vector<hsize_t> dims;
    f.keypoints.data = ReadDataset<float>(g.get(), "keypoints", H5T_NATIVE_FLOAT, where, &dims);
    if (dims.size() != 2 || dims[1] != 2) {
      throw ImportError(where + "/keypoints: expected shape [N, 2], got " + ShapeString(dims));
    }
    f.keypoints.cols = 2;
    // hloc puts pixel centres at integer coordinates; COLMAP at +0.5.
    for (float& v : f.keypoints.data) v += 0.5f;
    if (HasLink(g.get(), "descriptors")) {
      std::vector<float> t = ReadDataset<float>(g.get(), "descriptors", H5T_NATIVE_FLOAT, where, &dims);
      if (dims.size() != 2 || dims[1] != static_cast<hsize_t>(f.keypoints.rows())) {
        throw ImportError(where + "/descriptors: expected shape [D, N] with N = " +
                          std::to_string(f.keypoints.rows()) + " keypoints");
      }
      const int d = static_cast<int>(dims[0]), n = static_cast<int>(dims[1]);
      f.descriptors.is_float = true;
      f.descriptors.rows = n;
      f.descriptors.cols = d;
      f.descriptors.data_f32.resize(t.size());
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < d; ++j) f.descriptors.data_f32[static_cast<size_t>(i) * d + j] = t[static_cast<size_t>(j) * n + i];
      }
    }
    data->features[name] = std::move(f);
  }
}

}  // namespace

std::string HlocPairKey(const std::string& name0, const std::string& name1) {
  return DashName(name0) + "/" + DashName(name1);
}

ImportData ReadHlocH5(const std::string& features_path, const std::string& matches_path) {
  SilenceHdf5 silence;
  ImportData data;
  {
    if (H5Fis_hdf5(features_path.c_str()) <= 0) throw ImportError(features_path + ": not an HDF5 file (or missing)");
    H5Handle file = OpenFile(features_path, H5F_ACC_RDONLY);
    if (!file.ok()) throw ImportError(features_path + ": cannot open HDF5 file (truncated?)");
    CollectImages(file.get(), "", features_path, &data);
    if (data.features.empty()) throw ImportError(features_path + ": no image group with a 'keypoints' dataset");
  }
  // Dashed names back to image names; two images whose dashed names collide make a key ambiguous.
  std::map<std::string, std::string> by_dashed;
  std::map<std::string, bool> ambiguous;
  for (const auto& [name, f] : data.features) {
    const std::string dashed = DashName(name);
    if (by_dashed.count(dashed)) ambiguous[dashed] = true;
    by_dashed[dashed] = name;
  }
  if (H5Fis_hdf5(matches_path.c_str()) <= 0) throw ImportError(matches_path + ": not an HDF5 file (or missing)");
  H5Handle file = OpenFile(matches_path, H5F_ACC_RDONLY);
  if (!file.ok()) throw ImportError(matches_path + ": cannot open HDF5 file (truncated?)");
  auto resolve = [&](const std::string& dashed, const std::string& key) {
    if (ambiguous.count(dashed)) throw ImportError(matches_path + ":/" + key + ": image name '" + dashed + "' is ambiguous");
    const auto it = by_dashed.find(dashed);
    if (it == by_dashed.end()) {
      throw ImportError(matches_path + ":/" + key + ": unknown image '" + dashed + "' (not in " + features_path + ")");
    }
    return it->second;
  };
  for (const auto& g0_name : ChildNames(file.get())) {
    if (!IsGroup(file.get(), g0_name)) continue;
    H5Handle g0(H5Gopen2(file.get(), g0_name.c_str(), H5P_DEFAULT), H5Gclose);
    if (HasLink(g0.get(), "matches0")) {
      // hloc before 1.3 keyed a pair by one group "<name0>-<name1>"; names may hold '-', so the key cannot be split.
      throw ImportError(matches_path + ":/" + g0_name + ": a pair group at the top level (hloc's old flat layout, "
                        "'name0-name1'), whose image names cannot be split reliably; export with hloc's nested "
                        "layout (<name0>/<name1>/matches0)");
    }
    for (const auto& g1_name : ChildNames(g0.get())) {
      const std::string key = g0_name + "/" + g1_name;
      if (!IsGroup(g0.get(), g1_name)) continue;
      H5Handle g1(H5Gopen2(g0.get(), g1_name.c_str(), H5P_DEFAULT), H5Gclose);
      PairMatches p;
      p.name1 = resolve(g0_name, key);
      p.name2 = resolve(g1_name, key);
      p.source = matches_path + ":/" + key;
      std::vector<hsize_t> dims;
      if (HasLink(g1.get(), "matches0") && DatasetTypeClass(g1.get(), "matches0") != H5T_INTEGER) {
        throw ImportError(p.source + "/matches0: keypoint indices must be integers (hloc stores int16/int32); this "
                          "dataset is not an integer type");
      }
      const std::vector<int64_t> m0 = ReadDataset<int64_t>(g1.get(), "matches0", H5T_NATIVE_INT64, p.source, &dims);
      if (dims.size() != 1) throw ImportError(p.source + "/matches0: expected shape [N0], got " + ShapeString(dims));
      const size_t n0 = data.features[p.name1].keypoints.rows();
      const int64_t n1 = data.features[p.name2].keypoints.rows();
      if (m0.size() != n0) {
        throw ImportError(p.source + "/matches0: has " + std::to_string(m0.size()) + " entries, image '" + p.name1 +
                          "' has " + std::to_string(n0) + " keypoints");
      }
      for (size_t i = 0; i < m0.size(); ++i) {
        if (m0[i] < -1) throw ImportError(p.source + "/matches0[" + std::to_string(i) + "]: negative index other than -1");
        if (m0[i] >= n1) {
          throw ImportError(p.source + "/matches0[" + std::to_string(i) + "]: index " + std::to_string(m0[i]) +
                            " is out of range: image '" + p.name2 + "' has " + std::to_string(n1) + " keypoints");
        }
        if (m0[i] >= 0) p.matches.push_back(FeatureMatch{static_cast<uint32_t>(i), static_cast<uint32_t>(m0[i])});
      }
      data.pairs.push_back(std::move(p));
    }
  }
  if (data.pairs.empty()) throw ImportError(matches_path + ": no pair groups <name0>/<name1> with a 'matches0' dataset");
  return data;
}

namespace {

void WriteDataset(hid_t group, const std::string& name, hid_t file_type, hid_t mem_type,
                  const std::vector<hsize_t>& dims, const void* values) {
  H5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  H5Handle ds(H5Dcreate2(group, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
              H5Dclose);
  if (!ds.ok() || H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) < 0) {
    throw std::runtime_error("cannot write HDF5 dataset " + name);
  }
}

// Opens or creates the nested groups of `path` ("a/b/c").
hid_t OpenOrCreateGroups(hid_t file, const std::string& path) {
  hid_t current = H5Gopen2(file, "/", H5P_DEFAULT);
  size_t start = 0;
  while (start <= path.size()) {
    const size_t end = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, end - start);
    hid_t next = HasLink(current, part) ? H5Gopen2(current, part.c_str(), H5P_DEFAULT)
                                        : H5Gcreate2(current, part.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(current);
    if (next < 0) throw std::runtime_error("cannot create HDF5 group " + path);
    current = next;
    start = end + 1;
  }
  return current;
}

H5Handle CreateFile(const std::string& path) {
  H5Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw std::runtime_error(path + ": cannot create HDF5 file");
  return file;
}

}  // namespace

void WriteHlocFeatures(const std::string& path, const std::vector<std::string>& names,
                       const std::vector<ImageFeatures>& features, const std::vector<std::pair<int, int>>& image_sizes,
                       bool float16_keypoints) {
  SilenceHdf5 silence;
  H5Handle file = CreateFile(path);
  // IEEE half precision, as numpy's float16 is stored by h5py.
  H5Handle half(H5Tcopy(H5T_IEEE_F32LE), H5Tclose);
  H5Tset_fields(half.get(), 15, 10, 5, 0, 10);
  H5Tset_size(half.get(), 2);
  H5Tset_ebias(half.get(), 15);
  for (size_t i = 0; i < names.size(); ++i) {
    const ImageFeatures& f = features[i];
    H5Handle g(OpenOrCreateGroups(file.get(), names[i]), H5Gclose);
    const int n = f.keypoints.rows();
    std::vector<float> kp(static_cast<size_t>(n) * 2);
    for (int k = 0; k < n; ++k) {
      kp[2 * k] = f.keypoints.data[static_cast<size_t>(k) * f.keypoints.cols] - 0.5f;
      kp[2 * k + 1] = f.keypoints.data[static_cast<size_t>(k) * f.keypoints.cols + 1] - 0.5f;
    }
    WriteDataset(g.get(), "keypoints", float16_keypoints ? half.get() : H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                 {static_cast<hsize_t>(n), 2}, kp.data());
    if (f.descriptors.rows > 0) {
      const int d = f.descriptors.cols;
      std::vector<float> t(static_cast<size_t>(n) * d);
      for (int k = 0; k < n; ++k) {
        for (int j = 0; j < d; ++j) {
          const size_t src = static_cast<size_t>(k) * d + j;
          t[static_cast<size_t>(j) * n + k] = f.descriptors.is_float ? f.descriptors.data_f32[src]
                                                                     : static_cast<float>(f.descriptors.data_u8[src]);
        }
      }
      WriteDataset(g.get(), "descriptors", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {static_cast<hsize_t>(d), static_cast<hsize_t>(n)},
                   t.data());
    }
    std::vector<float> scores(n, 1.0f);
    WriteDataset(g.get(), "scores", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {static_cast<hsize_t>(n)}, scores.data());
    const int64_t size[2] = {image_sizes[i].first, image_sizes[i].second};
    WriteDataset(g.get(), "image_size", H5T_STD_I64LE, H5T_NATIVE_INT64, {2}, size);
  }
}

void WriteHlocMatches(const std::string& path, const std::vector<PairMatches>& pairs,
                      const std::vector<int>& num_keypoints_of_name1) {
  SilenceHdf5 silence;
  H5Handle file = CreateFile(path);
  for (size_t i = 0; i < pairs.size(); ++i) {
    const PairMatches& p = pairs[i];
    H5Handle g(OpenOrCreateGroups(file.get(), HlocPairKey(p.name1, p.name2)), H5Gclose);
    std::vector<int16_t> m0(num_keypoints_of_name1[i], -1);
    std::vector<float> s0(num_keypoints_of_name1[i], 0.0f);
    for (const auto& m : p.matches) {
      if (m.idx2 > 32767) throw std::invalid_argument(path + ": hloc's int16 matches0 cannot hold index " + std::to_string(m.idx2));
      m0.at(m.idx1) = static_cast<int16_t>(m.idx2);
      s0.at(m.idx1) = 1.0f;
    }
    WriteDataset(g.get(), "matches0", H5T_STD_I16LE, H5T_NATIVE_INT16, {m0.size()}, m0.data());
    WriteDataset(g.get(), "matching_scores0", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {s0.size()}, s0.data());
  }
}

}  // namespace superncn
