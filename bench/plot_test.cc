#include "bench/plot.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "tests/test_support.h"

namespace superncn {
namespace {

// Seven series in one panel: the legend wraps to the panel's width (2 entries a row), so every label is drawn.
TEST(Plot, LegendWrapsToTheFigureWidthAndEmptyInputIsRefused) {
  ::superncn::testing::TempDir dir;
  PlotPanel panel{"title", "x", "y", {}};
  for (int s = 0; s < 7; ++s) panel.series.push_back({"series " + std::to_string(s), {1, 2, 3}, {0.1, 0.5, 0.2 * s}});
  const std::string path = dir.File("one.png");
  WritePlot(path, {panel});
  const cv::Mat one = cv::imread(path);
  ASSERT_FALSE(one.empty());
  EXPECT_EQ(one.cols, 520);
  EXPECT_EQ(one.rows, 400 + 30 * 4 + 10);
  // The last legend row holds the seventh entry: some non-white pixels there.
  const cv::Mat last_row = one.rowRange(400 + 30 * 3, 400 + 30 * 4);
  EXPECT_LT(cv::mean(last_row)[0], 255.0);
  WritePlot(dir.File("two.png"), {panel, panel});
  EXPECT_EQ(cv::imread(dir.File("two.png")).rows, 400 + 30 * 2 + 10);  // 4 entries a row
  EXPECT_THROW(WritePlot(dir.File("none.png"), {}), std::invalid_argument);
}

}  // namespace
}  // namespace superncn
