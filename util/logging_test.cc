#include "util/logging.h"

#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <string>
#include <thread>
#include <vector>

#include "util/logging_flags.h"
#include "util/progress.h"

namespace superncn {
namespace {

// Restores the process-wide level after each test.
class LoggingTest : public ::testing::Test {
 protected:
  void TearDown() override { SetLogLevel(LogLevel::kInfo); }
};

TEST_F(LoggingTest, MessagesBelowTheLevelAreDroppedWholeLinesAreKept) {
  ::testing::internal::CaptureStderr();
  Log(LogLevel::kInfo) << "shown " << 1;
  Log(LogLevel::kDebug) << "hidden";
  SetLogLevel(LogLevel::kWarning);
  Log(LogLevel::kInfo) << "hidden too";
  Log(LogLevel::kWarning) << "warned\n";
  Log(LogLevel::kError) << "failed";
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "shown 1\nwarned\nfailed\n");
}

TEST_F(LoggingTest, ThreadsNeverInterleaveInsideALine) {
  ::testing::internal::CaptureStderr();
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([t] {
      for (int i = 0; i < 200; ++i) Log(LogLevel::kInfo) << "thread " << t << " message " << i << " end";
    });
  }
  for (auto& t : threads) t.join();
  const std::string out = ::testing::internal::GetCapturedStderr();
  int lines = 0;
  for (size_t start = 0; start < out.size();) {
    const size_t end = out.find('\n', start);
    ASSERT_NE(end, std::string::npos);
    const std::string line = out.substr(start, end - start);
    EXPECT_EQ(line.rfind("thread ", 0), 0u) << line;
    EXPECT_EQ(line.substr(line.size() - 4), " end") << line;
    ++lines;
    start = end + 1;
  }
  EXPECT_EQ(lines, 800);
}

TEST_F(LoggingTest, FlagsSetTheLevelAndRefuseATypo) {
  auto parse = [](std::vector<std::string> args) {
    CLI::App app;
    AddLogLevelFlags(&app);
    args.insert(args.begin(), "command");
    std::vector<const char*> argv;
    for (const auto& a : args) argv.push_back(a.c_str());
    app.parse(static_cast<int>(argv.size()), argv.data());
  };
  parse({"--log_level", "error"});
  EXPECT_EQ(CurrentLogLevel(), LogLevel::kError);
  parse({"--quiet"});
  EXPECT_EQ(CurrentLogLevel(), LogLevel::kWarning);
  try {
    parse({"--log_level", "verbose"});
    FAIL() << "accepted a typo";
  } catch (const CLI::ParseError& e) {
    EXPECT_NE(std::string(e.what()).find("debug, info, warning, error"), std::string::npos) << e.what();
  }
  EXPECT_EQ(CurrentLogLevel(), LogLevel::kWarning);  // unchanged by the refused value
}

TEST_F(LoggingTest, QuietHidesTheProgressLine) {
  SetLogLevel(LogLevel::kWarning);
  ::testing::internal::CaptureStderr();
  ProgressLine progress("images", 2);
  progress.Update(2);
  progress.Finish();
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
  SetLogLevel(LogLevel::kInfo);
  ::testing::internal::CaptureStderr();
  ProgressLine shown("images", 1);
  shown.Update(1);
  shown.Finish();
  EXPECT_NE(::testing::internal::GetCapturedStderr().find("images: 1 / 1"), std::string::npos);
}

}  // namespace
}  // namespace superncn
