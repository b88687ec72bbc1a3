// The one-writer lock of a database: an advisory lock (flock) on "<database>.lock", held by superncn_colmap_match or
// superncn_import for their whole run (writing, COLMAP's verification, mapping), so a second writer of the same
// database is refused at its start instead of interleaving with the first. SQLite's own locks only cover one
// transaction at a time. The lock file holds the holder's pid and is removed on release.
#pragma once

#include <string>

namespace superncn {

class DatabaseWriterLock {
 public:
  // Takes the lock, or throws DatabaseError naming the lock file and the process that holds it.
  explicit DatabaseWriterLock(const std::string& database_path);
  ~DatabaseWriterLock();
  DatabaseWriterLock(const DatabaseWriterLock&) = delete;
  DatabaseWriterLock& operator=(const DatabaseWriterLock&) = delete;

  // "<database_path>.lock".
  static std::string LockPath(const std::string& database_path);

 private:
  std::string lock_path_;
  int fd_ = -1;
};

}  // namespace superncn
