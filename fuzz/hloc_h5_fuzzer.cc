// hloc's features.h5 / matches.h5 import, structure-aware: the fuzz input decides a valid HDF5 file's layout (image
// and pair groups, dataset names, ranks, shapes, element types, values), which is written and then imported and
// validated as superncn_import --format hloc_h5 does. Raw-byte fuzzing of HDF5 would only exercise libhdf5's own
// parser; this reaches ours: every shape, type and index check. Any input gives data or an InputFileError, never a
// crash, a sanitizer report or a wrapped index. Links too: hard links (a group under itself is a cycle), soft links
// (dangling, or a loop) and external links (to the other file, or to a file that is not HDF5).
#include <fuzzer/FuzzedDataProvider.h>
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "formats/hloc_h5_format.h"
#include "fuzz/fuzz_input_file.h"

namespace {

const char* const kNames[] = {"a.jpg", "sub/b.jpg", "c-d.jpg", "e"};

struct TypeChoice {
  hid_t file_type, mem_type;
  size_t bytes;
};

TypeChoice PickType(FuzzedDataProvider* in) {
  switch (in->ConsumeIntegralInRange<int>(0, 6)) {
    case 0:
      return {H5T_STD_I16LE, H5T_NATIVE_INT16, 2};
    case 1:
      return {H5T_STD_I32LE, H5T_NATIVE_INT32, 4};
    case 2:
      return {H5T_STD_I64LE, H5T_NATIVE_INT64, 8};
    case 3:
      return {H5T_STD_U64LE, H5T_NATIVE_UINT64, 8};
    case 4:
      return {H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 8};
    case 5:
      return {H5T_STD_U8LE, H5T_NATIVE_UINT8, 1};
    default:
      return {H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, 4};
  }
}

// A dataset of random rank (1..3), shape (0..8 per axis), type and bytes under `group`.
void WriteDataset(FuzzedDataProvider* in, hid_t group, const char* name) {
  const int rank = in->ConsumeIntegralInRange<int>(1, 3);
  std::vector<hsize_t> dims(rank);
  size_t n = 1;
  for (auto& d : dims) {
    d = in->ConsumeIntegralInRange<hsize_t>(0, 8);
    n *= d;
  }
  const TypeChoice type = PickType(in);
  std::vector<uint8_t> bytes = in->ConsumeBytes<uint8_t>(n * type.bytes);
  bytes.resize(n * type.bytes, 0);
  const hid_t space = H5Screate_simple(rank, dims.data(), nullptr);
  const hid_t ds = H5Dcreate2(group, name, type.file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (ds >= 0 && n > 0) H5Dwrite(ds, type.mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data());
  if (ds >= 0) H5Dclose(ds);
  H5Sclose(space);
}

hid_t CreateGroups(hid_t file, const std::string& path) {
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t g = H5Gopen2(file, path.c_str(), H5P_DEFAULT);
  if (g < 0) g = H5Gcreate2(file, path.c_str(), lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Pclose(lcpl);
  return g;
}

// Up to 3 links in `file`, at the root or inside a group the layout may have made, to the root, a group, a missing
// path or themselves (soft), or into `other_file` or a file that is not HDF5 (external).
void AddLinks(FuzzedDataProvider* in, hid_t file, const std::string& other_file, const std::string& not_hdf5) {
  const int links = in->ConsumeIntegralInRange<int>(0, 3);
  for (int i = 0; i < links; ++i) {
    const std::string parent = in->ConsumeBool() ? "" : std::string(kNames[in->ConsumeIntegralInRange<int>(0, 3)]);
    const std::string name = (parent.empty() ? "" : parent + "/") + "link" + std::to_string(i);
    std::string target;
    switch (in->ConsumeIntegralInRange<int>(0, 3)) {
      case 0:
        target = "/";
        break;
      case 1:
        target = "/" + std::string(kNames[in->ConsumeIntegralInRange<int>(0, 3)]);
        break;
      case 2:
        target = "/missing";
        break;
      default:
        target = "/" + name;  // a soft link to itself
    }
    switch (in->ConsumeIntegralInRange<int>(0, 2)) {
      case 0:
        H5Lcreate_hard(file, target.c_str(), file, name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
        break;
      case 1:
        H5Lcreate_soft(target.c_str(), file, name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
        break;
      default:
        H5Lcreate_external((in->ConsumeBool() ? other_file : not_hdf5).c_str(), target.c_str(), file, name.c_str(),
                           H5P_DEFAULT, H5P_DEFAULT);
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  FuzzedDataProvider in(data, size);
  const std::string features = superncn::fuzz::WriteInputFile("features.h5", nullptr, 0);
  const std::string matches = superncn::fuzz::WriteInputFile("matches.h5", nullptr, 0);
  static const char kText[] = "not an HDF5 file\n";
  const std::string not_hdf5 =
      superncn::fuzz::WriteInputFile("text.h5", reinterpret_cast<const uint8_t*>(kText), sizeof(kText) - 1);
  {
    const hid_t file = H5Fcreate(features.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const int images = in.ConsumeIntegralInRange<int>(0, 4);
    for (int i = 0; i < images; ++i) {
      const hid_t g = CreateGroups(file, kNames[in.ConsumeIntegralInRange<int>(0, 3)]);
      if (g < 0) continue;
      if (in.ConsumeBool()) WriteDataset(&in, g, "keypoints");
      if (in.ConsumeBool()) WriteDataset(&in, g, "descriptors");
      if (in.ConsumeBool()) WriteDataset(&in, g, "scores");
      H5Gclose(g);
    }
    AddLinks(&in, file, matches, not_hdf5);
    H5Fclose(file);
  }
  {
    const hid_t file = H5Fcreate(matches.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const int pairs = in.ConsumeIntegralInRange<int>(0, 4);
    for (int i = 0; i < pairs; ++i) {
      std::string key = kNames[in.ConsumeIntegralInRange<int>(0, 3)];
      for (char& c : key) c = c == '/' ? '-' : c;  // hloc's dashed keys
      std::string second = kNames[in.ConsumeIntegralInRange<int>(0, 3)];
      for (char& c : second) c = c == '/' ? '-' : c;
      key += in.ConsumeBool() ? "/" + second : "-" + second;  // nested, or the old flat layout
      const hid_t g = CreateGroups(file, key);
      if (g < 0) continue;
      if (in.ConsumeBool()) WriteDataset(&in, g, "matches0");
      if (in.ConsumeBool()) WriteDataset(&in, g, "matching_scores0");
      H5Gclose(g);
    }
    AddLinks(&in, file, features, not_hdf5);
    H5Fclose(file);
  }
  try {
    superncn::ValidateImportData(superncn::ReadHlocH5(features, matches));
  } catch (const superncn::InputFileError&) {
  }
  return 0;
}
