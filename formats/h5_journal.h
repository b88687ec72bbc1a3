// A rollback journal under HDF5's writes. HDF5 changes a file's metadata in place and flushes it in address order,
// so a process killed while writing (or flushing) can leave old groups linking to objects never written: a file
// that no later run opens. Files opened for writing here go through a file driver that, before it changes a byte
// the file held when it was opened, appends the old bytes to "<file>.journal" (as SQLite's rollback journal);
// closing the file commits by removing the journal. A journal left over (its writer was killed) is rolled back at
// the next open: the file is then byte for byte as its last writer closed it.
// Each record is synced before its bytes change and the file before its journal goes (with a checksum per record,
// so that a crash's unsynced tail is never applied): a process kill or a machine crash leaves the file as at a close.
// Thread-safety: the driver is registered once per process; files are independent.
#pragma once

#include <hdf5.h>

#include <string>

namespace superncn::h5 {

// "<path>.journal".
std::string JournalPathOf(const std::string& path);

// A file access property list (close it with H5Pclose) that writes through the journal. Throws InputFileError when
// HDF5 refuses the driver.
hid_t JournaledFileAccess();

// Restores `path` from its left-over journal, if it has one, and removes the journal; returns whether it did.
// Throws InputFileError naming the file when another process holds it or it cannot be restored.
bool RollBackInterruptedWrite(const std::string& path);

}  // namespace superncn::h5
