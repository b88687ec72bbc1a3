#include "util/progress.h"

#include <gtest/gtest.h>

#include <string>

namespace superncn {
namespace {

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(ProgressLine, RedrawsAtMostTwiceASecondButAlwaysAtTheEnd) {
  testing::internal::CaptureStderr();
  ProgressLine progress("pairs", 1000);
  for (int done = 1; done <= 1000; ++done) progress.Update(done);  // well under half a second
  progress.Finish();
  const std::string out = testing::internal::GetCapturedStderr();
  EXPECT_LE(Count(out, "pairs: "), 4) << out;  // the last count, its ETA line and Finish(), perhaps one redraw
  EXPECT_NE(out.find("pairs: 1000 / 1000,"), std::string::npos) << out;
  EXPECT_NE(out.find("pairs: 1000 / 1000 done in"), std::string::npos) << out;
  EXPECT_EQ(out.find("pairs: 1 / 1000"), std::string::npos) << out;
}

TEST(ProgressLine, FinishReportsWhatWasDoneEvenIfLess) {
  testing::internal::CaptureStderr();
  ProgressLine progress("images", 10);
  progress.Update(4);
  progress.Finish();
  EXPECT_NE(testing::internal::GetCapturedStderr().find("images: 4 / 10 done in"), std::string::npos);
}

}  // namespace
}  // namespace superncn
