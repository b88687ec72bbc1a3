// Helpers shared by the tests: temporary folders, the shared data folder, file bytes.
#pragma once

#include <gtest/gtest.h>

#include <string>

namespace superncn::testing {

// A fresh empty folder under the system temp dir, removed by the destructor.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

// The folder `relative` under ../shared/data, or "" when absent.
std::string SharedDataPath(const std::string& relative);
// True under CI (CI=true): a missing data folder is then a failure, not a skip.
bool RunningInCI();
// The whole file as bytes ("" when missing).
std::string ReadFileBytes(const std::string& path);
// The project's build folder (for executables) and source folder.
std::string BinaryDir();
std::string SourceDir();
// Copies a folder's regular files (not recursive) into `dest`.
void CopyImages(const std::string& src, const std::string& dest, int max_files = -1);

}  // namespace superncn::testing

// Sets `var` to the shared data folder `relative`, or skips the test (fails it under CI) when absent.
#define SUPERNCN_REQUIRE_SHARED_DATA(var, relative)                                                 \
  const std::string var = ::superncn::testing::SharedDataPath(relative);                            \
  if (var.empty()) {                                                                                \
    if (::superncn::testing::RunningInCI()) FAIL() << "CI=true but ../shared/data/" << relative << " is missing"; \
    GTEST_SKIP() << "../shared/data/" << relative << " is absent: skipping (it is present in CI)";    \
  }
