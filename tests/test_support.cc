#include "tests/test_support.h"

#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

namespace superncn::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::random_device rd;
  for (;;) {
    const fs::path p =
        fs::temp_directory_path() / ("superncn_test_" + std::to_string(getpid()) + "_" + std::to_string(rd()));
    if (fs::create_directory(p)) {
      path_ = p.string();
      return;
    }
  }
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!std::getenv("SUPERNCN_KEEP_TEST_FILES")) fs::remove_all(path_, ec);
}

std::string SharedDataPath(const std::string& relative) {
  const char* env = std::getenv("SUPERNCN_SHARED_DATA_DIR");
  const fs::path root = env && *env ? fs::path(env) : fs::path(SourceDir()) / ".." / "shared" / "data";
  const fs::path p = root / relative;
  return fs::exists(p) ? fs::canonical(p).string() : "";
}

bool RunningInCI() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

std::vector<double> ReadLossColumn(const std::string& csv_path) {
  std::ifstream csv(csv_path);
  std::string line;
  std::getline(csv, line);  // header
  std::vector<double> values;
  while (std::getline(csv, line)) values.push_back(std::stod(line.substr(line.find(',') + 1)));
  return values;
}

std::string WithExifOrientation(const std::string& jpeg, int orientation) {
  if (jpeg.size() < 2 || static_cast<unsigned char>(jpeg[0]) != 0xFF || static_cast<unsigned char>(jpeg[1]) != 0xD8) {
    throw std::invalid_argument("WithExifOrientation: not a JPEG");
  }
  // APP1: "Exif\0\0", a big-endian TIFF header, IFD0 with one entry (0x0112 orientation, SHORT, count 1), no next IFD.
  const unsigned char app1[] = {
      0xFF, 0xE1, 0x00, 0x22, 'E',  'x',  'i',  'f',  0,    0,
      'M',  'M',  0x00, 0x2A, 0x00, 0x00, 0x00, 0x08, 0x00, 0x01,
      0x01, 0x12, 0x00, 0x03, 0x00, 0x00, 0x00, 0x01, 0x00, static_cast<unsigned char>(orientation),
      0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
  return jpeg.substr(0, 2) + std::string(reinterpret_cast<const char*>(app1), sizeof app1) + jpeg.substr(2);
}

std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string BinaryDir() {
  const char* env = std::getenv("SUPERNCN_BINARY_DIR");
  return env ? env : ".";
}

std::string SourceDir() {
  const char* env = std::getenv("SUPERNCN_SOURCE_DIR");
  return env ? env : "..";
}

void CopyImages(const std::string& src, const std::string& dest, int max_files) {
  fs::create_directories(dest);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(src)) {
    const auto ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".JPG" || ext == ".png" || ext == ".jpeg"))
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (size_t i = 0; i < files.size() && (max_files < 0 || static_cast<int>(i) < max_files); ++i) {
    fs::copy_file(files[i], fs::path(dest) / files[i].filename(), fs::copy_options::overwrite_existing);
  }
}

namespace {

// Rows of `table` through an open connection, without waiting for locks: -1 when the table cannot be read now
// (missing, or a writer holds the lock).
int CountRowsNow(sqlite3* db, const std::string& table) {
  sqlite3_stmt* stmt = nullptr;
  int n = -1;
  if (sqlite3_prepare_v2(db, ("SELECT COUNT(*) FROM " + table).c_str(), -1, &stmt, nullptr) == SQLITE_OK &&
      sqlite3_step(stmt) == SQLITE_ROW) {
    n = sqlite3_column_int(stmt, 0);
  }
  sqlite3_finalize(stmt);
  return n;
}

}  // namespace

int CountRows(const std::string& db_path, const std::string& table) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return -1;
  }
  const int n = CountRowsNow(db, table);
  sqlite3_close(db);
  return n;
}

int Spawn(const std::vector<std::string>& args, int niceness) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (niceness != 0 && nice(niceness) == -1) _exit(126);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

int KillWhenRowsReach(int pid, const std::string& db_path, const std::string& table, int min_rows) {
  // A poller that only reads between the writer's commits loses the race on a loaded machine: the writer holds the
  // exclusive lock for most of each commit (its fsyncs), so the poller's retries keep landing in the next one and its
  // first count came after the last commit (CI). So the gate is turned around: the poller holds a read lock nearly
  // all the time, which the writer's commit has to wait for (with its pending lock, no new reader gets in), and
  // releases it for a moment every kHold. Counts are taken, and the kill is sent, with the lock held, so the count is
  // exactly what the kill leaves committed, and the writer commits about one batch per release.
  constexpr auto kHold = std::chrono::milliseconds(5);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  sqlite3* reader = nullptr;
  int rows_at_kill = -1;
  bool ended = false;
  while (std::chrono::steady_clock::now() < deadline) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) {
      ended = true;
      break;
    }
    if (!reader && sqlite3_open_v2(db_path.c_str(), &reader, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
      sqlite3_close(reader);
      reader = nullptr;
      std::this_thread::sleep_for(std::chrono::microseconds(100));
      continue;
    }
    // No busy timeout: retry at once, so the lock is back the moment the writer's commit releases it.
    const int n =
        sqlite3_exec(reader, "BEGIN", nullptr, nullptr, nullptr) == SQLITE_OK ? CountRowsNow(reader, table) : -1;
    if (n < 0) {
      const int error = sqlite3_errcode(reader);
      sqlite3_exec(reader, "ROLLBACK", nullptr, nullptr, nullptr);
      if (error != SQLITE_BUSY) {  // no table yet: a fresh connection reads the new schema
        sqlite3_close(reader);
        reader = nullptr;
      }
      // A short sleep, not a yield: on a loaded machine a waking sleeper preempts promptly, a yielder queues last.
      std::this_thread::sleep_for(std::chrono::microseconds(50));
      continue;
    }
    if (n >= min_rows) {
      kill(pid, SIGKILL);
      rows_at_kill = n;
      break;
    }
    std::this_thread::sleep_for(kHold);
    sqlite3_exec(reader, "COMMIT", nullptr, nullptr, nullptr);
  }
  if (!ended) {
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
  }
  if (reader) {
    sqlite3_exec(reader, "COMMIT", nullptr, nullptr, nullptr);
    sqlite3_close(reader);
  }
  return rows_at_kill;
}

namespace {

// Whether process pid holds a descriptor of `file` (compared by its canonical path).
bool HoldsOpen(int pid, const fs::path& file) {
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::error_code link_ec;
    if (fs::read_symlink(fd.path(), link_ec) == file) return true;
  }
  return false;
}

}  // namespace

bool KillInsideAWriteAfterACommit(int pid, const std::string& file, uintmax_t growth) {
  // Looked at running, the file's size, its journal and the writer's descriptors change between the looks; stopped,
  // they are one state, and the kill lands in exactly that state.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  const std::string journal = file + ".journal";
  uintmax_t closed_size = 0, committed_size = 0;
  bool have_closed_size = false, committed = false;
  while (std::chrono::steady_clock::now() < deadline) {
    kill(pid, SIGSTOP);
    int status = 0;
    if (waitpid(pid, &status, WUNTRACED) != pid || !WIFSTOPPED(status)) return false;  // it ended
    std::error_code ec;
    const uintmax_t size = fs::file_size(file, ec);
    if (!ec) {
      const bool open = HoldsOpen(pid, fs::canonical(file, ec)) || fs::exists(journal);
      if (committed && (open || size > committed_size)) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return true;
      }
      if (!open && !have_closed_size) {
        closed_size = size;
        have_closed_size = true;
      } else if (!open && size > closed_size + growth) {
        committed = true;
        committed_size = size;
      }
    }
    kill(pid, SIGCONT);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return false;
}

}  // namespace superncn::testing
