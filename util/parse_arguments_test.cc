#include "util/parse_arguments.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace superncn {
namespace {

TEST(ParseArgumentsInOrder, KeepsTheOrderTheArgumentsWereTypedIn) {
  CLI::App app;
  std::vector<std::string> names;
  int count = 0;
  app.add_option("--name", names);
  app.add_option("--count", count);
  ParseArgumentsInOrder(&app, {"--name", "first", "--count", "3", "--name=second"});
  EXPECT_EQ(names, (std::vector<std::string>{"first", "second"}));
  EXPECT_EQ(count, 3);
  EXPECT_THROW(ParseArgumentsInOrder(&app, {"--nmae", "x"}), CLI::ParseError);
}

}  // namespace
}  // namespace superncn
