#include "util/files.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace superncn {

std::string CreatingPathOf(const std::string& path) { return path + ".creating"; }

int LinkWholeFileIntoPlace(const std::string& whole, const std::string& path) {
  int error = 0;
  if (link(whole.c_str(), path.c_str()) != 0) {
    error = errno;
    if (error != EEXIST && (error == EPERM || error == ENOTSUP || error == EOPNOTSUPP) &&
        access(path.c_str(), F_OK) != 0 && std::rename(whole.c_str(), path.c_str()) == 0) {
      error = 0;
    }
  }
  std::remove(whole.c_str());
  return error;
}

}  // namespace superncn
