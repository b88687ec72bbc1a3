#include "util/command_main.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace superncn {
namespace {

TEST(RunCommandMain, ReturnsTheCommandsCodeAndTurnsAnEscapedExceptionIntoAnError) {
  char name[] = "superncn_test";
  char* argv[] = {name, nullptr};
  EXPECT_EQ(RunCommandMain(1, argv, [](int argc, char** argv) { return argc == 1 && argv[0] ? 7 : 0; }), 7);
  testing::internal::CaptureStderr();
  const int code = RunCommandMain(1, argv, [](int, char**) -> int { throw std::invalid_argument("db.db: broken"); });
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(code, EXIT_FAILURE);
  EXPECT_EQ(err, "error: db.db: broken\n");
}

}  // namespace
}  // namespace superncn
