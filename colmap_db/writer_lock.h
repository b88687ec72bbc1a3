// The one-writer lock of a database: an advisory lock (flock) on "<database>.lock", held by superncn_colmap_match or
// superncn_import for their whole run (writing, COLMAP's verification, mapping), so a second writer of the same
// database is refused at its start instead of interleaving with the first. SQLite's own locks only cover one
// transaction at a time. The lock file holds the holder's pid and is removed on release. It is named by the file's
// resolved path, so a symbolic link to the database takes the same lock; a database that exists is also locked
// itself (flock, which SQLite's fcntl locks do not see), so a hard link to it is refused as well.
#pragma once

#include <string>

namespace superncn {

class DatabaseWriterLock {
 public:
  // Takes the lock, or throws DatabaseError naming the lock file and the process that holds it. lock_file_itself:
  // also flock the file at database_path when it exists (the SQLite database; not an HDF5 file, which HDF5 flocks
  // on open).
  explicit DatabaseWriterLock(const std::string& database_path, bool lock_file_itself = false);
  ~DatabaseWriterLock();
  DatabaseWriterLock(const DatabaseWriterLock&) = delete;
  DatabaseWriterLock& operator=(const DatabaseWriterLock&) = delete;

  // "<database_path with its symbolic links resolved>.lock".
  static std::string LockPath(const std::string& database_path);

 private:
  void LockTheFileItself(const std::string& database_path);

  std::string lock_path_;
  int fd_ = -1;
  int file_fd_ = -1;  // the database itself, when lock_file_itself and it exists
};

}  // namespace superncn
