#include "util/image_files.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <stdexcept>

namespace superncn {

namespace fs = std::filesystem;

std::vector<std::string> ListImageNames(const std::string& image_root) {
  if (!fs::is_directory(image_root)) throw std::invalid_argument(image_root + ": image folder does not exist");
  static const char* kExtensions[] = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
  // Names are the paths under the folder as listed (lexically, links not followed), as COLMAP stores them.
  fs::path root = fs::path(image_root).lexically_normal();
  if (root.filename().empty()) root = root.parent_path();
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(image_root)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (std::find(std::begin(kExtensions), std::end(kExtensions), ext) == std::end(kExtensions)) continue;
    names.push_back(entry.path().lexically_normal().lexically_relative(root).generic_string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string FileFingerprint(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot read");
  uint64_t h = 1469598103934665603ull;
  char buffer[1 << 16];
  while (in.read(buffer, sizeof buffer) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i)
      h = (h ^ static_cast<unsigned char>(buffer[i])) * 1099511628211ull;
  }
  std::ostringstream ss;
  ss << std::hex << std::setw(16) << std::setfill('0') << h;
  return ss.str();
}

std::vector<std::string> ReadImageList(const std::string& list_path) {
  std::ifstream in(list_path);
  if (!in) throw std::invalid_argument(list_path + ": cannot open image list");
  std::vector<std::string> names;
  std::map<std::string, int> first_line;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::string where = list_path + ":" + std::to_string(line_no);
    if (line.find_first_of(" \t") != std::string::npos)
      throw std::invalid_argument(where + ": image names cannot contain spaces");
    const auto [it, first] = first_line.emplace(line, line_no);
    if (!first) {
      throw std::invalid_argument(where + ": image '" + line + "' is listed again (first on line " +
                                  std::to_string(it->second) + ")");
    }
    names.push_back(line);
  }
  return names;
}

}  // namespace superncn
