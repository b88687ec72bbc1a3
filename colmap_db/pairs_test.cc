#include "colmap_db/pairs.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/test_support.h"

namespace superncn {
namespace {

TEST(Pairs, ExhaustiveAndSequential) {
  const std::vector<std::string> names = {"a", "b", "c", "d"};
  EXPECT_EQ(ExhaustivePairs(names).size(), 6u);
  const auto seq = SequentialPairs(names, 2);
  EXPECT_EQ(seq, (ImagePairNames{{"a", "b"}, {"a", "c"}, {"b", "c"}, {"b", "d"}, {"c", "d"}}));
  EXPECT_THROW(SequentialPairs(names, 0), std::invalid_argument);
}

TEST(Pairs, ReadsAPairsFileAndNamesBadLines) {
  testing::TempDir dir;
  std::ofstream(dir.File("p.txt")) << "# comment\na b\n\nb a\nc d\n";
  EXPECT_EQ(ReadPairsFile(dir.File("p.txt"), {"a", "b", "c", "d"}), (ImagePairNames{{"a", "b"}, {"c", "d"}}));
  try {
    ReadPairsFile(dir.File("p.txt"), {"a", "b", "c"});
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("p.txt:5: unknown image 'd'"), std::string::npos) << e.what();
  }
  std::ofstream(dir.File("q.txt")) << "a b c\n";
  EXPECT_THROW(ReadPairsFile(dir.File("q.txt"), {}), std::invalid_argument);
  std::ofstream(dir.File("s.txt")) << "a a\n";
  EXPECT_THROW(ReadPairsFile(dir.File("s.txt"), {}), std::invalid_argument);
  // A folder reads as an empty stream: refused by name, not taken for a list without pairs.
  std::filesystem::create_directories(dir.File("folder"));
  EXPECT_EQ(testing::ErrorOf<std::invalid_argument>([&] { ReadPairsFile(dir.File("folder"), {"a"}); }),
            dir.File("folder") + ": is a folder, not a pairs file");
}

// A list in memory is checked as a file's lines are, each pair named by its index.
TEST(Pairs, AListInMemoryIsCheckedAsAFileIs) {
  EXPECT_EQ(CheckPairList({{"a", "b"}, {"b", "a"}, {"c", "d"}}, {"a", "b", "c", "d"}),
            (ImagePairNames{{"a", "b"}, {"c", "d"}}));
  EXPECT_EQ(CheckPairList({}, {"a", "b"}), ImagePairNames{});
  EXPECT_EQ(testing::ErrorOf<std::invalid_argument>([] {
              CheckPairList({{"a", "b"}, {"a", "x"}}, {"a", "b"});
            }),
            "pairs[1]: unknown image 'x'");
  EXPECT_EQ(testing::ErrorOf<std::invalid_argument>([] {
              CheckPairList({{"a", "a"}}, {"a", "b"});
            }),
            "pairs[0]: image 'a' is paired with itself");
}

}  // namespace
}  // namespace superncn
