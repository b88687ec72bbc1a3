#include "formats/shards.h"

#include <algorithm>
#include <filesystem>
#include <regex>
#include <stdexcept>

namespace superncn {
namespace fs = std::filesystem;

Shard ParseShard(const std::string& text) {
  if (text.empty()) return {};
  static const std::regex pattern(R"(([0-9]{1,6})/([0-9]{1,6}))");
  std::smatch m;
  if (!std::regex_match(text, m, pattern)) throw std::invalid_argument("--shard '" + text + "' is not K/N (e.g. 2/8)");
  Shard s{std::stoi(m[1]), std::stoi(m[2])};
  if (s.count < 1 || s.index < 1 || s.index > s.count) {
    throw std::invalid_argument("--shard '" + text + "': K must be in [1, N]");
  }
  return s;
}

std::string ShardPath(const std::string& path, const Shard& shard) {
  if (!shard.sharded()) return path;
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + ".shard-" + std::to_string(shard.index) + "-of-" +
                             std::to_string(shard.count) + p.extension().string()))
      .string();
}

std::vector<std::string> FilesWithShards(const std::string& path) {
  std::vector<std::string> files;
  if (fs::exists(path)) files.push_back(path);
  const fs::path p(path);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir)) return files;
  const std::string prefix = p.stem().string() + ".shard-", suffix = p.extension().string();
  const std::regex numbers(R"([0-9]+-of-[0-9]+)");
  std::vector<std::string> shards;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= prefix.size() + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    if (!std::regex_match(name.substr(prefix.size(), name.size() - prefix.size() - suffix.size()), numbers)) continue;
    shards.push_back((p.parent_path() / name).string());
  }
  std::sort(shards.begin(), shards.end());
  files.insert(files.end(), shards.begin(), shards.end());
  return files;
}

std::vector<std::string> FilesWithShardsExceptSiblings(const std::string& path, const Shard& running) {
  std::vector<std::string> files = FilesWithShards(path);
  if (!running.sharded()) return files;
  files.erase(std::remove_if(files.begin(), files.end(),
                             [&](const std::string& file) {
                               for (int k = 1; k <= running.count; ++k) {
                                 if (k != running.index && file == ShardPath(path, {k, running.count})) return true;
                               }
                               return false;
                             }),
              files.end());
  return files;
}

}  // namespace superncn
