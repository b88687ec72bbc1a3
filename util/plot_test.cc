#include "util/plot.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <iterator>

#include "tests/test_support.h"
#include "util/subprocess.h"

namespace superncn {
namespace {

// Width and height from a PNG's IHDR chunk (bytes 16..23, big-endian); {0, 0} when it is no PNG.
std::pair<int, int> PngSize(const std::string& path) {
  const std::string bytes = testing::ReadFileBytes(path);
  if (bytes.size() < 24 || bytes.compare(1, 3, "PNG") != 0) return {0, 0};
  auto be32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(bytes[at + i]);
    return static_cast<int>(v);
  };
  return {be32(16), be32(20)};
}

TEST(Plot, DrawsThePanelsFromTheCsvItWritesBesideThePng) {
  testing::TempDir dir;
  PlotPanel panel{"pose, 5 deg", "distance", "success ratio", {}};
  for (int s = 0; s < 7; ++s) {
    panel.series.push_back({"method \"" + std::to_string(s) + "\", v9", {1, 2, 3}, {0.1, 0.5, 0.1 * s}});
  }
  panel.series[0].y[1] = std::numeric_limits<double>::quiet_NaN();  // skipped, not drawn
  WritePlot(dir.File("two.png"), {panel, panel});
  EXPECT_EQ(PngSize(dir.File("two.png")), std::make_pair(1050, 450));  // 5.25 x 4.5 inches a panel at 100 dpi
  const std::string csv = testing::ReadFileBytes(dir.File("two.plot.csv"));
  EXPECT_EQ(csv.rfind("panel,title,x_label,y_label,y_min,y_max,series,x,y\n", 0), 0u);
  EXPECT_NE(csv.find("1,\"pose, 5 deg\",\"distance\",\"success ratio\",0,1,\"method \"\"6\"\", v9\",3,0.6"),
            std::string::npos)
      << csv;
  EXPECT_THROW(WritePlot(dir.File("none.png"), {}), std::invalid_argument);
  PlotPanel uneven = panel;
  uneven.series[0].y.pop_back();
  EXPECT_THROW(WritePlot(dir.File("uneven.png"), {uneven}), std::invalid_argument);
}

TEST(Plot, TheLogModeDrawsTrainingColumnsAndNamesAMissingOne) {
  testing::TempDir dir;
  {
    std::ofstream log(dir.File("log.csv"));
    log << "step,loss,detector\n";
    for (int i = 1; i <= 120; ++i) log << i << "," << 10.0 / i << "," << 1.0 + 0.01 * (i % 7) << "\n";
  }
  const std::string script = PlotScriptPath();
  ProcessResult r = RunProcess({"/usr/bin/python3", script, "log", dir.File("log.csv"), dir.File("loss.png"),
                                "--columns", "loss", "detector", "--title", "stage 1"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(PngSize(dir.File("loss.png")), std::make_pair(900, 500));
  r = RunProcess({"/usr/bin/python3", script, "log", dir.File("log.csv"), dir.File("x.png"), "--columns", "nope"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("log.csv: no column 'nope' (has step, loss, detector)"), std::string::npos) << r.output;
}

TEST(Plot, APlotterFailureNamesTheFigure) {
  testing::TempDir dir;
  setenv("SUPERNCN_PLOT_SCRIPT", dir.File("missing.py").c_str(), 1);
  PlotPanel panel{"t", "x", "y", {{"a", {1, 2}, {0.2, 0.4}}}};
  try {
    WritePlot(dir.File("fig.png"), {panel});
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("fig.png: plotting failed"), std::string::npos) << e.what();
  }
  unsetenv("SUPERNCN_PLOT_SCRIPT");
}

}  // namespace
}  // namespace superncn
