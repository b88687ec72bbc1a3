#include "formats/colmap_text_format.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace superncn {
namespace fs = std::filesystem;
namespace {

std::vector<std::string> SplitWhitespace(const std::string& line) {
  std::vector<std::string> tokens;
  std::istringstream ss(line);
  std::string t;
  while (ss >> t) tokens.push_back(t);
  return tokens;
}

bool ParseFloat(const std::string& s, float* out) {
  errno = 0;
  char* end = nullptr;
  const float v = std::strtof(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || errno == ERANGE) return false;
  *out = v;
  return true;
}

bool ParseIndex(const std::string& s, uint64_t max_value, uint64_t* out) {
  if (s.empty() || s.size() > 19) return false;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
  }
  *out = std::stoull(s);
  return *out <= max_value;
}

std::string Loc(const std::string& path, int line) { return path + ":" + std::to_string(line); }

}  // namespace

ImageFeatures ReadColmapTextFeatures(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputFileError(path + ": cannot open keypoint file");
  ImageFeatures f;
  f.source = path;
  std::string line;
  int line_no = 0;
  uint64_t n = 0, d = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty()) continue;
    if (tokens.size() != 2 || !ParseIndex(tokens[0], 100000000, &n) || !ParseIndex(tokens[1], 100000, &d)) {
      throw InputFileError(Loc(path, line_no) + ": expected the header 'N D' (keypoint count, descriptor size)");
    }
    break;
  }
  if (line_no == 0 || line.empty()) throw InputFileError(path + ": empty keypoint file (no 'N D' header)");
  // A keypoint line holds 4 + D values of at least 2 bytes each ("0 "): a header promising more lines than the file
  // can hold is refused before anything is allocated for them.
  std::error_code size_error;
  const uint64_t file_bytes = fs::file_size(path, size_error);
  const uint64_t most_lines = size_error ? n : file_bytes / (2 * (4 + d));
  if (n > most_lines) {
    throw InputFileError(path + ": truncated: the header promises " + std::to_string(n) + " keypoints with " +
                         std::to_string(d) + " descriptor values each, more than its " + std::to_string(file_bytes) +
                         " bytes can hold");
  }
  f.keypoints.cols = 4;
  f.keypoints.data.reserve(n * 4);
  f.descriptors.rows = d > 0 ? static_cast<int>(n) : 0;
  f.descriptors.cols = static_cast<int>(d);
  f.descriptors.data_u8.reserve(n * d);
  uint64_t read = 0;
  while (read < n && std::getline(in, line)) {
    ++line_no;
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty()) continue;
    if (tokens.size() != 4 + d) {
      throw InputFileError(Loc(path, line_no) + ": keypoint line has " + std::to_string(tokens.size()) +
                           " values, expected " + std::to_string(4 + d) + " (x y scale orientation + " +
                           std::to_string(d) + " descriptor values)");
    }
    for (int i = 0; i < 4; ++i) {
      float v = 0;
      if (!ParseFloat(tokens[i], &v) || !std::isfinite(v)) {
        throw InputFileError(Loc(path, line_no) + ": '" + tokens[i] + "' is not a finite number");
      }
      f.keypoints.data.push_back(v);
    }
    for (uint64_t i = 0; i < d; ++i) {
      uint64_t v = 0;
      if (!ParseIndex(tokens[4 + i], 255, &v)) {
        throw InputFileError(Loc(path, line_no) + ": descriptor value '" + tokens[4 + i] +
                             "' is not an integer in [0, 255]");
      }
      f.descriptors.data_u8.push_back(static_cast<uint8_t>(v));
    }
    ++read;
  }
  if (read < n) {
    throw InputFileError(path + ": truncated: the header promises " + std::to_string(n) + " keypoints, the file has " +
                         std::to_string(read));
  }
  while (std::getline(in, line)) {
    ++line_no;
    if (!SplitWhitespace(line).empty()) {
      throw InputFileError(Loc(path, line_no) + ": more keypoint lines than the header's " + std::to_string(n));
    }
  }
  return f;
}

std::vector<PairMatches> ReadColmapTextMatches(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputFileError(path + ": cannot open match list");
  std::vector<PairMatches> pairs;
  std::string line;
  int line_no = 0;
  bool in_block = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty()) {
      in_block = false;
      continue;
    }
    if (!in_block) {
      if (tokens[0][0] == '#') continue;
      if (tokens.size() != 2) {
        throw InputFileError(Loc(path, line_no) + ": expected a pair header 'name1 name2', got " +
                             std::to_string(tokens.size()) + " fields");
      }
      PairMatches p;
      p.name1 = tokens[0];
      p.name2 = tokens[1];
      p.source = Loc(path, line_no);
      p.source_file = path;
      p.first_match_line = line_no + 1;
      pairs.push_back(std::move(p));
      in_block = true;
      continue;
    }
    uint64_t a = 0, b = 0;
    if (tokens.size() != 2 || !ParseIndex(tokens[0], UINT32_MAX, &a) || !ParseIndex(tokens[1], UINT32_MAX, &b)) {
      throw InputFileError(Loc(path, line_no) +
                           ": expected a match line 'idx1 idx2' (non-negative integers) or a blank "
                           "line ending pair " +
                           pairs.back().name1 + " " + pairs.back().name2);
    }
    PairMatches& p = pairs.back();
    p.matches.push_back(FeatureMatch{static_cast<uint32_t>(a), static_cast<uint32_t>(b)});
  }
  return pairs;
}

std::vector<std::string> ListColmapTextFeatureNames(const std::string& keypoints_dir) {
  if (!fs::is_directory(keypoints_dir)) throw InputFileError(keypoints_dir + ": keypoints folder does not exist");
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(keypoints_dir)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".txt") continue;
    std::string rel = fs::relative(entry.path(), keypoints_dir).generic_string();
    names.push_back(rel.substr(0, rel.size() - 4));
  }
  std::sort(names.begin(), names.end());
  return names;
}

ImportData ReadColmapText(const std::string& keypoints_dir, const std::vector<std::string>& image_names,
                          const std::string& matches_path) {
  ImportData data;
  for (const auto& name : image_names) {
    data.features[name] = ReadColmapTextFeatures((fs::path(keypoints_dir) / (name + ".txt")).string());
  }
  data.pairs = ReadColmapTextMatches(matches_path);
  return data;
}

void WriteColmapTextFeatures(const std::string& path, const ImageFeatures& f) {
  const auto& kp = f.keypoints;
  if (kp.cols != 2 && kp.cols != 4) throw std::invalid_argument(path + ": text keypoints need 2 or 4 columns");
  if (f.descriptors.is_float) throw std::invalid_argument(path + ": the text format holds uint8 descriptors only");
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  const int n = kp.rows();
  const int d = f.descriptors.rows > 0 ? f.descriptors.cols : 0;
  out << n << " " << d << "\n";
  out.precision(9);
  for (int i = 0; i < n; ++i) {
    const float* row = &kp.data[static_cast<size_t>(i) * kp.cols];
    out << row[0] << " " << row[1] << " " << (kp.cols == 4 ? row[2] : 1.0f) << " " << (kp.cols == 4 ? row[3] : 0.0f);
    for (int j = 0; j < d; ++j) out << " " << static_cast<int>(f.descriptors.data_u8[static_cast<size_t>(i) * d + j]);
    out << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

void WriteColmapTextMatches(const std::string& path, const std::vector<PairMatches>& pairs) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path + ": cannot write");
  for (const auto& p : pairs) {
    out << p.name1 << " " << p.name2 << "\n";
    for (const auto& m : p.matches) out << m.idx1 << " " << m.idx2 << "\n";
    out << "\n";
  }
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace superncn
