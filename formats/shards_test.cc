#include "formats/shards.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/test_support.h"

namespace superncn {
namespace {

TEST(Shards, ParseEveryNthItemAndRefuseWhatIsNotKOfN) {
  EXPECT_FALSE(ParseShard("").sharded());
  const Shard s = ParseShard("2/3");
  EXPECT_TRUE(s.sharded());
  std::vector<size_t> taken;
  for (size_t i = 0; i < 8; ++i) {
    if (s.Contains(i)) taken.push_back(i);
  }
  EXPECT_EQ(taken, (std::vector<size_t>{1, 4, 7}));
  for (const std::string bad : {"0/3", "4/3", "2", "a/b", "1/0", "-1/2", "1/2/3"}) {
    EXPECT_THROW(ParseShard(bad), std::invalid_argument) << bad;
  }
}

TEST(Shards, FilesLieBesideTheUnshardedOneAndAreFoundInNameOrder) {
  testing::TempDir dir;
  const std::string path = dir.File("run.features.h5");
  EXPECT_EQ(ShardPath(path, ParseShard("")), path);
  EXPECT_EQ(ShardPath(path, ParseShard("2/4")), dir.File("run.features.shard-2-of-4.h5"));
  EXPECT_TRUE(FilesWithShards(path).empty());
  for (const std::string name : {"run.features.shard-2-of-4.h5", "run.features.shard-1-of-4.h5",
                                 "run.features.shard-x-of-4.h5", "run.matches.shard-1-of-4.h5", "run.features.h5"}) {
    std::ofstream(dir.File(name)) << "x";
  }
  EXPECT_EQ(FilesWithShards(path), (std::vector<std::string>{path, dir.File("run.features.shard-1-of-4.h5"),
                                                             dir.File("run.features.shard-2-of-4.h5")}));
}

TEST(Shards, ARunningShardLeavesOutTheFilesOfTheShardsBesideIt) {
  testing::TempDir dir;
  const std::string path = dir.File("run.matches.h5");
  for (const std::string name : {"run.matches.h5", "run.matches.shard-1-of-3.h5", "run.matches.shard-2-of-3.h5",
                                 "run.matches.shard-3-of-3.h5", "run.matches.shard-1-of-2.h5"}) {
    std::ofstream(dir.File(name)) << "x";
  }
  // Shard 2/3 keeps its own file, the unsharded one and an earlier run's 1/2, not 1/3 and 3/3.
  EXPECT_EQ(FilesWithShardsExceptSiblings(path, ParseShard("2/3")),
            (std::vector<std::string>{path, dir.File("run.matches.shard-1-of-2.h5"),
                                      dir.File("run.matches.shard-2-of-3.h5")}));
  EXPECT_EQ(FilesWithShardsExceptSiblings(path, ParseShard("")), FilesWithShards(path));
}

}  // namespace
}  // namespace superncn
