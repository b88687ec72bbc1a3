#include "tests/test_support.h"

#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace superncn::testing {
namespace fs = std::filesystem;

TempDir::TempDir() {
  std::random_device rd;
  for (;;) {
    const fs::path p = fs::temp_directory_path() / ("superncn_test_" + std::to_string(getpid()) + "_" + std::to_string(rd()));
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
    if (e.is_regular_file() && (ext == ".jpg" || ext == ".JPG" || ext == ".png" || ext == ".jpeg")) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (size_t i = 0; i < files.size() && (max_files < 0 || static_cast<int>(i) < max_files); ++i) {
    fs::copy_file(files[i], fs::path(dest) / files[i].filename(), fs::copy_options::overwrite_existing);
  }
}

}  // namespace superncn::testing
