// The one reader of the benchmarks' small text ground-truth files: `#` comments and blank lines skipped, every
// other line handed over as a stream with its "file:line" for error messages.
#pragma once

#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>

namespace superncn {

inline void ForEachDataLine(const std::string& path,
                            const std::function<void(std::istringstream& fields, const std::string& where)>& fn) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string line;
  for (int line_no = 1; std::getline(in, line); ++line_no) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream fields(line);
    fn(fields, path + ":" + std::to_string(line_no));
  }
}

}  // namespace superncn
