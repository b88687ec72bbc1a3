#include "formats/hloc_h5_format.h"

#include <algorithm>
#include <functional>
#include <map>

#include "formats/h5_file.h"

namespace superncn {
using h5::ChildNames;
using h5::HasLink;
using h5::IsGroup;
using h5::ReadDataset;
using h5::ShapeString;
using h5::WriteDataset;
namespace {

// Walks the image groups of features.h5 (a group holding a `keypoints` dataset is an image).
void CollectImages(hid_t group, const std::string& prefix, const std::string& file, bool with_descriptors,
                   h5::VisitedGroups* visited, ImportData* data) {
  visited->Enter(group);
  for (const auto& child : ChildNames(group)) {
    if (!IsGroup(group, child)) continue;
    h5::Handle g(H5Gopen2(group, child.c_str(), H5P_DEFAULT), H5Gclose);
    const std::string name = prefix.empty() ? child : prefix + "/" + child;
    if (!HasLink(g.get(), "keypoints")) {
      CollectImages(g.get(), name, file, with_descriptors, visited, data);
      continue;
    }
    const std::string where = file + ":/" + name;
    ImageFeatures f;
    f.source = where;
    std::vector<hsize_t> dims;
    f.keypoints.data = ReadDataset<float>(g.get(), "keypoints", H5T_NATIVE_FLOAT, where, &dims);
    if (dims.size() != 2 || dims[1] != 2) {
      throw InputFileError(where + "/keypoints: expected shape [N, 2], got " + ShapeString(dims));
    }
    f.keypoints.cols = 2;
    // hloc puts pixel centres at integer coordinates; COLMAP at +0.5.
    for (float& v : f.keypoints.data) v += 0.5f;
    if (with_descriptors && HasLink(g.get(), "descriptors")) {
      std::vector<float> t = ReadDataset<float>(g.get(), "descriptors", H5T_NATIVE_FLOAT, where, &dims);
      if (dims.size() != 2 || dims[1] != static_cast<hsize_t>(f.keypoints.rows())) {
        throw InputFileError(where + "/descriptors: expected shape [D, N] with N = " +
                             std::to_string(f.keypoints.rows()) + " keypoints");
      }
      const int d = static_cast<int>(dims[0]), n = static_cast<int>(dims[1]);
      f.descriptors.is_float = true;
      f.descriptors.rows = n;
      f.descriptors.cols = d;
      f.descriptors.data_f32.resize(t.size());
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < d; ++j)
          f.descriptors.data_f32[static_cast<size_t>(i) * d + j] = t[static_cast<size_t>(j) * n + i];
      }
    }
    const auto seen = data->features.find(name);
    if (seen != data->features.end()) {  // the same image in two files (shards): it must be the same image
      if (seen->second.keypoints.data != f.keypoints.data) {
        throw InputFileError(where + ": image '" + name + "' has other keypoints than in " + seen->second.source);
      }
      continue;
    }
    data->features[name] = std::move(f);
  }
}

void ReadMatchesFile(const std::string& matches_path, const std::string& features_path,
                     const std::map<std::string, std::string>& by_dashed, const std::map<std::string, bool>& ambiguous,
                     ImportData* out) {
  ImportData& data = *out;
  const h5::Handle file = h5::OpenFile(matches_path, /*writable=*/false);
  auto resolve = [&](const std::string& dashed, const std::string& key) {
    if (ambiguous.count(dashed))
      throw InputFileError(matches_path + ":/" + key + ": image name '" + dashed + "' is ambiguous");
    const auto it = by_dashed.find(dashed);
    if (it == by_dashed.end()) {
      throw InputFileError(matches_path + ":/" + key + ": unknown image '" + dashed + "' (not in " + features_path +
                           ")");
    }
    return it->second;
  };
  for (const auto& g0_name : ChildNames(file.get())) {
    if (!IsGroup(file.get(), g0_name)) continue;
    h5::Handle g0(H5Gopen2(file.get(), g0_name.c_str(), H5P_DEFAULT), H5Gclose);
    if (HasLink(g0.get(), "matches0")) {
      // hloc before 1.3 keyed a pair by one group "<name0>-<name1>"; names may hold '-', so the key cannot be split.
      throw InputFileError(matches_path + ":/" + g0_name +
                           ": a pair group at the top level (hloc's old flat layout, "
                           "'name0-name1'), whose image names cannot be split reliably; export with hloc's nested "
                           "layout (<name0>/<name1>/matches0)");
    }
    for (const auto& g1_name : ChildNames(g0.get())) {
      const std::string key = g0_name + "/" + g1_name;
      if (!IsGroup(g0.get(), g1_name)) continue;
      h5::Handle g1(H5Gopen2(g0.get(), g1_name.c_str(), H5P_DEFAULT), H5Gclose);
      PairMatches p;
      p.name1 = resolve(g0_name, key);
      p.name2 = resolve(g1_name, key);
      p.source = matches_path + ":/" + key;
      std::vector<hsize_t> dims;
      if (HasLink(g1.get(), "matches0") && h5::DatasetTypeClass(g1.get(), "matches0") != H5T_INTEGER) {
        throw InputFileError(p.source +
                             "/matches0: keypoint indices must be integers (hloc stores int16/int32); this "
                             "dataset is not an integer type");
      }
      const std::vector<int64_t> m0 = ReadDataset<int64_t>(g1.get(), "matches0", H5T_NATIVE_INT64, p.source, &dims);
      if (dims.size() != 1) throw InputFileError(p.source + "/matches0: expected shape [N0], got " + ShapeString(dims));
      const size_t n0 = data.features[p.name1].keypoints.rows();
      const int64_t n1 = data.features[p.name2].keypoints.rows();
      if (m0.size() != n0) {
        throw InputFileError(p.source + "/matches0: has " + std::to_string(m0.size()) + " entries, image '" + p.name1 +
                             "' has " + std::to_string(n0) + " keypoints");
      }
      for (size_t i = 0; i < m0.size(); ++i) {
        if (m0[i] < -1)
          throw InputFileError(p.source + "/matches0[" + std::to_string(i) + "]: negative index other than -1");
        if (m0[i] >= n1) {
          throw InputFileError(p.source + "/matches0[" + std::to_string(i) + "]: index " + std::to_string(m0[i]) +
                               " is out of range: image '" + p.name2 + "' has " + std::to_string(n1) + " keypoints");
        }
        if (m0[i] >= 0) p.matches.push_back(FeatureMatch{static_cast<uint32_t>(i), static_cast<uint32_t>(m0[i])});
      }
      data.pairs.push_back(std::move(p));
    }
  }
}

}  // namespace

std::string HlocKeyName(const std::string& name) {
  std::string out = name;
  std::replace(out.begin(), out.end(), '/', '-');
  return out;
}

std::string HlocPairKey(const std::string& name0, const std::string& name1) {
  return HlocKeyName(name0) + "/" + HlocKeyName(name1);
}

ImportData ReadHlocH5(const std::string& features_path, const std::string& matches_path, bool with_descriptors) {
  return ReadHlocH5(std::vector<std::string>{features_path}, std::vector<std::string>{matches_path}, with_descriptors);
}

ImportData ReadHlocH5(const std::vector<std::string>& features_paths, const std::vector<std::string>& matches_paths,
                      bool with_descriptors) {
  h5::SilenceErrors silence;
  ImportData data;
  for (const std::string& features_path : features_paths) {
    const h5::Handle file = h5::OpenFile(features_path, /*writable=*/false);
    h5::VisitedGroups visited;
    CollectImages(file.get(), "", features_path, with_descriptors, &visited, &data);
  }
  const std::string features_path = features_paths.empty() ? "" : features_paths.front();
  if (data.features.empty()) throw InputFileError(features_path + ": no image group with a 'keypoints' dataset");
  // Dashed names back to image names; two images whose dashed names collide make a key ambiguous.
  std::map<std::string, std::string> by_dashed;
  std::map<std::string, bool> ambiguous;
  for (const auto& [name, f] : data.features) {
    const std::string dashed = HlocKeyName(name);
    if (by_dashed.count(dashed)) ambiguous[dashed] = true;
    by_dashed[dashed] = name;
  }
  for (const std::string& matches_path : matches_paths)
    ReadMatchesFile(matches_path, features_path, by_dashed, ambiguous, &data);
  if (data.pairs.empty()) {
    throw InputFileError(matches_paths.front() + ": no pair groups <name0>/<name1> with a 'matches0' dataset");
  }
  return data;
}

void WriteHlocFeatures(const std::string& path, const std::vector<std::string>& names,
                       const std::vector<ImageFeatures>& features, const std::vector<std::pair<int, int>>& image_sizes,
                       bool float16_keypoints) {
  h5::SilenceErrors silence;
  const h5::Handle file = h5::CreateFile(path);
  const h5::Handle half = h5::HalfFloatType();
  for (size_t i = 0; i < names.size(); ++i) {
    const ImageFeatures& f = features[i];
    const h5::Handle g = h5::OpenOrCreateGroups(file.get(), names[i]);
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
          t[static_cast<size_t>(j) * n + k] =
              f.descriptors.is_float ? f.descriptors.data_f32[src] : static_cast<float>(f.descriptors.data_u8[src]);
        }
      }
      WriteDataset(g.get(), "descriptors", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT,
                   {static_cast<hsize_t>(d), static_cast<hsize_t>(n)}, t.data());
    }
    std::vector<float> scores(n, 1.0f);
    WriteDataset(g.get(), "scores", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {static_cast<hsize_t>(n)}, scores.data());
    const int64_t size[2] = {image_sizes[i].first, image_sizes[i].second};
    WriteDataset(g.get(), "image_size", H5T_STD_I64LE, H5T_NATIVE_INT64, {2}, size);
  }
}

void WriteHlocMatches(const std::string& path, const std::vector<PairMatches>& pairs,
                      const std::vector<int>& num_keypoints_of_name1) {
  h5::SilenceErrors silence;
  const h5::Handle file = h5::CreateFile(path);
  for (size_t i = 0; i < pairs.size(); ++i) {
    const PairMatches& p = pairs[i];
    const h5::Handle g = h5::OpenOrCreateGroups(file.get(), HlocPairKey(p.name1, p.name2));
    std::vector<int16_t> m0(num_keypoints_of_name1[i], -1);
    std::vector<float> s0(num_keypoints_of_name1[i], 0.0f);
    for (const auto& m : p.matches) {
      if (m.idx2 > 32767)
        throw std::invalid_argument(path + ": hloc's int16 matches0 cannot hold index " + std::to_string(m.idx2));
      m0.at(m.idx1) = static_cast<int16_t>(m.idx2);
      s0.at(m.idx1) = 1.0f;
    }
    WriteDataset(g.get(), "matches0", H5T_STD_I16LE, H5T_NATIVE_INT16, {m0.size()}, m0.data());
    WriteDataset(g.get(), "matching_scores0", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {s0.size()}, s0.data());
  }
}

}  // namespace superncn
