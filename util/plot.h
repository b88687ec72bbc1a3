// Line plots for the evaluation report: the panels are written as a CSV beside the PNG (the numbers stay with the
// figure), which util/plot_csv.py draws with matplotlib, the project's one plotting path (loss curves and benchmarks
// use the same script).
#pragma once

#include <string>
#include <vector>

namespace superncn {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;  // same length; non-finite values are skipped
};

struct PlotPanel {
  std::string title, x_label, y_label;
  std::vector<PlotSeries> series;
  double y_min = 0, y_max = 1;  // fixed y range (success ratios and precisions live in [0, 1])
};

// Writes <path without .png>.plot.csv and draws it into `path` (panels side by side, one shared legend) with
// /usr/bin/python3 and PlotScriptPath(); throws naming the path and the plotter's error when it cannot.
void WritePlot(const std::string& path, const std::vector<PlotPanel>& panels);
// util/plot_csv.py: $SUPERNCN_PLOT_SCRIPT, else the installed share/superncn/plot_csv.py beside the running binary,
// else the source tree's.
std::string PlotScriptPath();

}  // namespace superncn
