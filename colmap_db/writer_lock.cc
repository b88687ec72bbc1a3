#include "colmap_db/writer_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>

#include "colmap_db/database.h"

namespace superncn {
namespace {

std::string ReadHolder(int fd) {
  char buf[64] = {0};
  const ssize_t n = pread(fd, buf, sizeof(buf) - 1, 0);
  std::string holder = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
  while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
  return holder.empty() ? "unknown" : holder;
}

}  // namespace

std::string DatabaseWriterLock::LockPath(const std::string& database_path) {
  std::error_code error;
  const std::filesystem::path resolved = std::filesystem::weakly_canonical(database_path, error);
  return (error ? database_path : resolved.string()) + ".lock";
}

DatabaseWriterLock::DatabaseWriterLock(const std::string& database_path, bool lock_file_itself)
    : lock_path_(LockPath(database_path)) {
  // A holder that releases unlinks the file; a lock taken on such an unlinked file is no lock: retry on the new one.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw DatabaseError(lock_path_ + ": cannot create the writer lock file: " + std::strerror(errno));
    }
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int error = errno;
      const std::string holder = ReadHolder(fd);
      close(fd);
      if (error == EWOULDBLOCK) {
        throw DatabaseError(database_path + ": another process (pid " + holder +
                            ") is writing this database (it "
                            "holds " +
                            lock_path_ + "); wait for it to finish");
      }
      throw DatabaseError(lock_path_ + ": cannot lock: " + std::strerror(error));
    }
    struct stat held {
    }, named{};
    if (fstat(fd, &held) == 0 && stat(lock_path_.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev) {
      const std::string pid = std::to_string(getpid()) + "\n";
      if (ftruncate(fd, 0) != 0 || pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
        close(fd);
        throw DatabaseError(lock_path_ + ": cannot write the writer lock file: " + std::strerror(errno));
      }
      fd_ = fd;
      if (lock_file_itself) LockTheFileItself(database_path);
      return;
    }
    close(fd);
  }
  throw DatabaseError(lock_path_ + ": the writer lock file keeps being replaced; is another writer looping?");
}

void DatabaseWriterLock::LockTheFileItself(const std::string& database_path) {
  const int fd = open(database_path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return;  // not there yet: it is created under the lock above, and no other name can reach it
  if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    close(fd);
    unlink(lock_path_.c_str());
    close(fd_);
    fd_ = -1;
    throw DatabaseError(database_path + (error == EWOULDBLOCK
                                             ? ": another process is writing this database under another name (a "
                                               "hard link to it); wait for it to finish"
                                             : ": cannot lock: " + std::string(std::strerror(error))));
  }
  file_fd_ = fd;
}

DatabaseWriterLock::~DatabaseWriterLock() {
  if (file_fd_ >= 0) close(file_fd_);
  if (fd_ < 0) return;
  unlink(lock_path_.c_str());  // before the release, so a waiter never locks a file that stays behind
  close(fd_);
}

}  // namespace superncn
