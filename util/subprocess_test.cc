#include "util/subprocess.h"

#include <gtest/gtest.h>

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
