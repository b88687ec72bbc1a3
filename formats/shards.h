// Shards of a staged run (Slurm job arrays, or several processes on one machine): shard K of N takes every N-th
// image or pair, starting with the K-th, and writes its own file, <stem>.shard-K-of-N<ext> beside the unsharded one;
// the later stages read the unsharded file and every shard file beside it.
#pragma once

#include <string>
#include <vector>

namespace superncn {

struct Shard {
  int index = 1;  // 1-based
  int count = 1;
  bool sharded() const { return count > 1; }
  // Whether item i (0-based, in the run's order) belongs to this shard.
  bool Contains(size_t i) const { return static_cast<int>(i % count) == index - 1; }
};

// "" -> 1/1; "K/N" with 1 <= K <= N; throws std::invalid_argument naming --shard otherwise.
Shard ParseShard(const std::string& text);
// path itself for 1/1, else <stem>.shard-K-of-N<ext> ("x.features.h5" -> "x.features.shard-2-of-4.h5").
std::string ShardPath(const std::string& path, const Shard& shard);
// path (when it exists) and every shard file of it that exists, in name order.
std::vector<std::string> FilesWithShards(const std::string& path);
// FilesWithShards(path) less the other shards of `running`'s count: the tasks beside it (one Slurm array) write
// those while it runs, so opening them would race their writers (HDF5 locks a file while it is open), and, holding
// the other items, they never hold its own. For 1/1, FilesWithShards(path).
std::vector<std::string> FilesWithShardsExceptSiblings(const std::string& path, const Shard& running);

}  // namespace superncn
