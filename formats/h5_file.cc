#include "formats/h5_file.h"

#include <sys/types.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "formats/h5_journal.h"

namespace superncn::h5 {

Handle OpenFile(const std::string& path, bool writable) {
  if (!std::filesystem::exists(path)) throw InputFileError(path + ": no such file");
  RollBackInterruptedWrite(path);  // a writer killed before it closed the file: back to its last close
  if (H5Fis_hdf5(path.c_str()) <= 0) throw InputFileError(path + ": not an HDF5 file");
  const Handle access(writable ? JournaledFileAccess() : H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
  Handle file(H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, access.get()), H5Fclose);
  if (!file.ok()) {
    throw InputFileError(path + (writable
                                     ? ": cannot open HDF5 file for writing (truncated, or open in another process?)"
                                     : ": cannot open HDF5 file (truncated, or being written by another process?)"));
  }
  return file;
}

Handle CreateFile(const std::string& path) {
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) throw InputFileError(path + ": cannot create HDF5 file");
  return file;
}

bool HasLink(hid_t group, const std::string& name) { return H5Lexists(group, name.c_str(), H5P_DEFAULT) > 0; }

std::string ObjectPath(hid_t object) {
  std::string file(static_cast<size_t>(std::max<ssize_t>(H5Fget_name(object, nullptr, 0), 0)), '\0');
  if (!file.empty()) H5Fget_name(object, file.data(), file.size() + 1);
  std::string path(static_cast<size_t>(std::max<ssize_t>(H5Iget_name(object, nullptr, 0), 0)), '\0');
  if (!path.empty()) H5Iget_name(object, path.data(), path.size() + 1);
  return file + ":" + (path.empty() ? "/" : path);
}

std::string ChildPath(hid_t parent, const std::string& name) {
  std::string where = ObjectPath(parent);
  if (where.back() != '/') where += "/";
  return where + name;
}

bool IsGroup(hid_t parent, const std::string& name) {
  H5O_info_t info;
  if (H5Oget_info_by_name2(parent, name.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) {
    throw InputFileError(ChildPath(parent, name) +
                         ": cannot be read (a damaged file: restore it or delete it to start again)");
  }
  return info.type == H5O_TYPE_GROUP;
}

std::vector<std::string> ChildNames(hid_t group) {
  struct Walk {
    std::vector<std::string> names;
    std::string foreign;  // the first soft or external link
  } walk;
  const herr_t status = H5Literate(
      group, H5_INDEX_NAME, H5_ITER_INC, nullptr,
      [](hid_t, const char* name, const H5L_info_t* info, void* out) -> herr_t {
        auto* w = static_cast<Walk*>(out);
        if (info->type != H5L_TYPE_HARD) {
          if (w->foreign.empty()) w->foreign = name;
          return 0;
        }
        w->names.push_back(name);
        return 0;
      },
      &walk);
  if (status < 0) {
    throw InputFileError(ObjectPath(group) +
                         ": its entries cannot be read (a damaged file: restore it or delete it to start again)");
  }
  if (!walk.foreign.empty()) {
    throw InputFileError(
        ChildPath(group, walk.foreign) +
        ": a soft or external link; these files hold only groups and datasets (refused, not followed)");
  }
  return walk.names;
}

void VisitedGroups::Enter(hid_t group) {
  std::string identity;
#if H5_VERSION_GE(1, 12, 0)
  H5O_info2_t info;
  if (H5Oget_info3(group, &info, H5O_INFO_BASIC) >= 0) {
    identity.assign(reinterpret_cast<const char*>(&info.token), sizeof(info.token));
  }
#else
  H5O_info_t info;
  if (H5Oget_info2(group, &info, H5O_INFO_BASIC) >= 0) {
    identity.assign(reinterpret_cast<const char*>(&info.addr), sizeof(info.addr));
  }
#endif
  if (identity.empty()) throw InputFileError(ObjectPath(group) + ": cannot identify the group");
  if (!seen_.insert(identity).second) {
    throw InputFileError(ObjectPath(group) +
                         ": a group reached a second time (a hard-link cycle, or two links to one group)");
  }
}

H5T_class_t DatasetTypeClass(hid_t parent, const std::string& name) {
  Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) return H5T_NO_CLASS;
  Handle type(H5Dget_type(ds.get()), H5Tclose);
  return type.ok() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
}

std::string ShapeString(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

Handle OpenOrCreateGroups(hid_t file, const std::string& path) {
  hid_t current = H5Gopen2(file, "/", H5P_DEFAULT);
  size_t start = 0;
  while (start <= path.size()) {
    const size_t end = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, end - start);
    hid_t next = HasLink(current, part) ? H5Gopen2(current, part.c_str(), H5P_DEFAULT)
                                        : H5Gcreate2(current, part.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    H5Gclose(current);
    if (next < 0) throw InputFileError("cannot create HDF5 group " + path);
    current = next;
    start = end + 1;
  }
  return Handle(current, H5Gclose);
}

Handle OpenGroup(hid_t file, const std::string& path) {
  // Each level must exist: H5Gopen2 on a missing path would print nothing but fail anyway; checking keeps it quiet.
  hid_t current = H5Gopen2(file, "/", H5P_DEFAULT);
  size_t start = 0;
  while (current >= 0 && start <= path.size()) {
    const size_t end = std::min(path.find('/', start), path.size());
    const std::string part = path.substr(start, end - start);
    const hid_t next =
        HasLink(current, part) && IsGroup(current, part) ? H5Gopen2(current, part.c_str(), H5P_DEFAULT) : -1;
    H5Gclose(current);
    current = next;
    start = end + 1;
  }
  return Handle(current, H5Gclose);
}

void WriteDataset(hid_t group, const std::string& name, hid_t file_type, hid_t mem_type,
                  const std::vector<hsize_t>& dims, const void* values) {
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle ds(H5Dcreate2(group, name.c_str(), file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  if (!ds.ok() || H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values) < 0) {
    throw InputFileError("cannot write HDF5 dataset " + name + " (disk full?)");
  }
}

void WriteStringAttribute(hid_t object, const std::string& name, const std::string& value) {
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle attr(H5Acreate2(object, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  const std::string padded = value.empty() ? std::string(1, '\0') : value;
  if (!attr.ok() || H5Awrite(attr.get(), type.get(), padded.data()) < 0) {
    throw InputFileError("cannot write HDF5 attribute " + name);
  }
}

std::string ReadStringAttribute(hid_t object, const std::string& name, const std::string& fallback) {
  if (H5Aexists(object, name.c_str()) <= 0) return fallback;
  Handle attr(H5Aopen(object, name.c_str(), H5P_DEFAULT), H5Aclose);
  Handle type(H5Aget_type(attr.get()), H5Tclose);
  if (!type.ok() || H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) > 0) {
    throw InputFileError("HDF5 attribute " + name + " is not a fixed-length string");
  }
  std::string value(H5Tget_size(type.get()), '\0');
  if (H5Aread(attr.get(), type.get(), value.data()) < 0) throw InputFileError("cannot read HDF5 attribute " + name);
  while (!value.empty() && value.back() == '\0') value.pop_back();
  return value;
}

Handle HalfFloatType() {
  Handle half(H5Tcopy(H5T_IEEE_F32LE), H5Tclose);
  H5Tset_fields(half.get(), 15, 10, 5, 0, 10);
  H5Tset_size(half.get(), 2);
  H5Tset_ebias(half.get(), 15);
  return half;
}

bool ExactInHalfPrecision(const std::vector<float>& values) {
  for (const float v : values) {
    uint32_t bits;
    std::memcpy(&bits, &v, sizeof(bits));
    const uint32_t magnitude = bits & 0x7FFFFFFFu;
    if (magnitude == 0) continue;
    const int exponent = static_cast<int>(magnitude >> 23) - 127;
    const uint32_t significand = (magnitude & 0x7FFFFFu) | 0x800000u;  // 24 bits, value = significand x 2^(e - 23)
    if (exponent > 15 || exponent < -24) return false;                 // beyond 65504 (or inf, NaN), below 2^-24
    // Half keeps 10 bits after the leading one when normal (exponent >= -14), down to the bit of 2^-24 below.
    const int dropped = exponent >= -14 ? 13 : -1 - exponent;
    if ((significand & ((1u << dropped) - 1)) != 0) return false;
  }
  return true;
}

void WriteFloatDataset(hid_t group, const std::string& name, const std::vector<hsize_t>& dims,
                       const std::vector<float>& values) {
  if (ExactInHalfPrecision(values)) {
    const Handle half = HalfFloatType();
    WriteDataset(group, name, half.get(), H5T_NATIVE_FLOAT, dims, values.data());
  } else {
    WriteDataset(group, name, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, dims, values.data());
  }
}

}  // namespace superncn::h5
