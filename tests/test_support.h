// Helpers shared by the tests: temporary folders, the shared data folder, file bytes.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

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
// The second column (a training log's loss) of every row of a CSV file after its header line.
std::vector<double> ReadLossColumn(const std::string& csv_path);
// The whole file as bytes ("" when missing).
std::string ReadFileBytes(const std::string& path);
// A JPEG's bytes with an EXIF segment holding only the orientation tag (1-8) inserted after its SOI marker, as a
// camera writes it for a photo taken in portrait or upside down.
std::string WithExifOrientation(const std::string& jpeg, int orientation);
// The project's build folder (for executables) and source folder.
std::string BinaryDir();
std::string SourceDir();
// Copies a folder's regular files (not recursive) into `dest`.
void CopyImages(const std::string& src, const std::string& dest, int max_files = -1);

// The message of the E that f throws, or "" when it throws none (another exception type propagates).
template <typename E = std::exception>
std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "";
}

// Rows of a table, read with a fresh read-only connection (-1 when it cannot be read).
int CountRows(const std::string& db_path, const std::string& table);
// Starts argv[0] with the arguments (stdout/stderr inherited) at the given nice level and returns its pid.
int Spawn(const std::vector<std::string>& args, int niceness = 0);
// Holds a read lock on the database at db_path nearly all the time (the writer's commits wait for it) and counts
// `table` under it; once it has >= min_rows rows, SIGKILLs pid with the lock held, reaps it and returns that count
// (exactly what the kill leaves committed). Returns -1 when the process ended on its own first or 300 s passed.
int KillWhenRowsReach(int pid, const std::string& db_path, const std::string& table, int min_rows);
// For a writer that opens, writes and closes `file` per entry (the stage files): stops pid every couple of
// milliseconds and looks at it stopped. Once a write has grown the file by more than `growth` bytes past its size at
// the first look with the file closed, and that write has closed (the writer holds no descriptor of it, and no
// journal is left), at least one entry is committed; the kill then comes at the next look that finds the file open
// (inside the next entry's write) or another commit. Reaps pid; returns whether it killed before pid ended.
bool KillInsideAWriteAfterACommit(int pid, const std::string& file, uintmax_t growth);

}  // namespace superncn::testing

// Sets `var` to the shared data folder `relative`, or skips the test (fails it under CI) when absent.
#define SUPERNCN_REQUIRE_SHARED_DATA(var, relative)                                                               \
  const std::string var = ::superncn::testing::SharedDataPath(relative);                                          \
  if (var.empty()) {                                                                                              \
    if (::superncn::testing::RunningInCI()) FAIL() << "CI=true but ../shared/data/" << relative << " is missing"; \
    GTEST_SKIP() << "../shared/data/" << relative << " is absent: skipping (it is present in CI)";                \
  }
