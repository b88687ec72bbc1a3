#include "util/subprocess.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace superncn {
namespace {

TEST(Subprocess, CapturesBothStreamsAndTheExitCode) {
  const ProcessResult r = RunProcess({"sh", "-c", "echo out; echo err >&2; exit 3"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_NE(r.output.find("out"), std::string::npos);
  EXPECT_NE(r.output.find("err"), std::string::npos);
  EXPECT_EQ(RunProcess({"sh", "-c", "printf 'a\\nb\\nc\\n'"}).Tail(2), "b\nc\n");
}

TEST(Subprocess, ASignalIsReportedAs128PlusItsNumber) {
  EXPECT_EQ(RunProcess({"sh", "-c", "kill -9 $$"}).exit_code, 128 + 9);
}

TEST(Subprocess, AMissingProgramExits127AndIsNamed) {
  EXPECT_EQ(FindInPath("superncn-no-such-program"), "");
  EXPECT_NE(FindInPath("sh"), "");
  const ProcessResult r = RunProcess({"superncn-no-such-program"});
  EXPECT_EQ(r.exit_code, 127);
  EXPECT_NE(r.output.find("cannot run superncn-no-such-program"), std::string::npos) << r.output;
  EXPECT_THROW(RunProcess({}), std::invalid_argument);
}

}  // namespace
}  // namespace superncn

namespace superncn {
namespace {

// Whether `pid` is still a running process (not gone, not a zombie waiting for its new parent to reap it).
bool Running(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string pid_field, name, state;
  return static_cast<bool>(stat >> pid_field >> name >> state) && state != "Z" && state != "X";
}

// A killed command takes its child with it (a kill -9 during verification left COLMAP writing to the database).
TEST(Subprocess, TheChildDiesWithTheCommand) {
  char dir_template[] = "/tmp/superncn_subprocess_XXXXXX";
  ASSERT_NE(mkdtemp(dir_template), nullptr);
  const std::string pid_file = std::string(dir_template) + "/pid";
  const pid_t command = fork();
  ASSERT_GE(command, 0);
  if (command == 0) {
    RunProcess({"sh", "-c", "echo $$ > " + pid_file + "; exec sleep 60"});
    _exit(0);
  }
  pid_t child = 0;
  for (int i = 0; i < 500 && child == 0; ++i) {
    usleep(10000);
    std::ifstream in(pid_file);
    in >> child;
  }
  ASSERT_GT(child, 0) << "the child never started";
  EXPECT_TRUE(Running(child));
  kill(command, SIGKILL);
  waitpid(command, nullptr, 0);
  bool gone = false;
  for (int i = 0; i < 300 && !gone; ++i) {
    usleep(10000);
    gone = !Running(child);
  }
  EXPECT_TRUE(gone) << "the child " << child << " outlived the command";
  if (!gone) kill(child, SIGKILL);
  std::filesystem::remove_all(dir_template);
}

}  // namespace
}  // namespace superncn
