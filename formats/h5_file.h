// A small RAII layer over HDF5's C API, shared by hloc's formats and the project's features / matches files.
// Errors throw InputFileError naming the file and the key.
#pragma once

#include <hdf5.h>

#include <set>
#include <string>
#include <vector>

#include "formats/import_data.h"

namespace superncn::h5 {

// Closes an HDF5 handle on scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& other) noexcept : id_(other.id_), close_(other.close_) { other.id_ = -1; }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// HDF5 prints its error stack to stderr by default; we report our own messages instead.
struct SilenceErrors {
  SilenceErrors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};

// Opens an existing HDF5 file, first rolling back a killed writer's journal (h5_journal.h); writable, it writes
// through the journal until it is closed. Throws InputFileError naming it when it is missing, not HDF5, or unreadable.
Handle OpenFile(const std::string& path, bool writable);
// Creates (truncates) a file.
Handle CreateFile(const std::string& path);

bool HasLink(hid_t group, const std::string& name);
// Whether the existing link `name` is a group (false: a dataset); throws InputFileError naming it when its object
// header cannot be read (a damaged file), so no walk skips what it cannot read.
bool IsGroup(hid_t parent, const std::string& name);
// The names of a group's links. Stage and hloc files hold only hard links: a soft or external link (which could
// point anywhere, a loop or another file among them) throws InputFileError naming the file and the link; so does a
// group whose links cannot be read (a damaged file), which is refused, never partly listed.
std::vector<std::string> ChildNames(hid_t group);
// "file:/path" of an open object, for messages.
std::string ObjectPath(hid_t object);
// "file:/path/name" of a link of an open group, for messages.
std::string ChildPath(hid_t parent, const std::string& name);

// The groups a recursive walk has entered, by object identity, so that a hard-link cycle (or a second link to one
// group) is refused instead of walked forever.
class VisitedGroups {
 public:
  // Throws InputFileError naming the group when it was entered before.
  void Enter(hid_t group);

 private:
  std::set<std::string> seen_;  // object identities (address or token bytes)
};
// The type class of a dataset (H5T_NO_CLASS when it cannot be opened).
H5T_class_t DatasetTypeClass(hid_t parent, const std::string& name);
std::string ShapeString(const std::vector<hsize_t>& dims);
// Opens or creates the nested groups of `path` ("a/b/c").
Handle OpenOrCreateGroups(hid_t file, const std::string& path);
// Opens the nested group `path`, or returns a handle that is not ok().
Handle OpenGroup(hid_t file, const std::string& path);

// Reads a whole dataset converted to `mem_type`; returns its dimensions. `where` names the file and group.
template <typename T>
std::vector<T> ReadDataset(hid_t parent, const std::string& name, hid_t mem_type, const std::string& where,
                           std::vector<hsize_t>* dims) {
  Handle ds(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (!ds.ok()) throw InputFileError(where + "/" + name + ": missing dataset");
  Handle space(H5Dget_space(ds.get()), H5Sclose);
  const int rank = H5Sget_simple_extent_ndims(space.get());
  if (rank < 0 || rank > 4) throw InputFileError(where + "/" + name + ": unreadable dataspace");
  dims->assign(rank, 0);
  H5Sget_simple_extent_dims(space.get(), dims->data(), nullptr);
  size_t n = 1;
  for (hsize_t d : *dims) n *= d;
  std::vector<T> values(n);
  if (n > 0 && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) < 0) {
    throw InputFileError(where + "/" + name + ": cannot read (truncated file or unsupported type)");
  }
  return values;
}

void WriteDataset(hid_t group, const std::string& name, hid_t file_type, hid_t mem_type,
                  const std::vector<hsize_t>& dims, const void* values);

// String attributes of an object (a file's root group, a group).
void WriteStringAttribute(hid_t object, const std::string& name, const std::string& value);
// The attribute's value, or `fallback` when it is absent.
std::string ReadStringAttribute(hid_t object, const std::string& name, const std::string& fallback = "");

// IEEE half precision, as numpy's float16 is stored by h5py.
Handle HalfFloatType();
// Whether every value is exactly an IEEE half-precision number (normal, subnormal or zero): such values are written
// in half precision and read back bit for bit (WriteFloatDataset).
bool ExactInHalfPrecision(const std::vector<float>& values);
// A float dataset of `dims`, in half precision when ExactInHalfPrecision(values), else float32: reading it back as
// NATIVE_FLOAT gives `values` exactly either way.
void WriteFloatDataset(hid_t group, const std::string& name, const std::vector<hsize_t>& dims,
                       const std::vector<float>& values);

}  // namespace superncn::h5
