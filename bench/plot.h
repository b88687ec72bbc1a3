// Minimal line plots to PNG with OpenCV (no plotting library is packaged for C++ here): the report's figures.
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

// Draws the panels side by side (one shared legend) and writes a PNG; throws naming the path when it cannot.
void WritePlot(const std::string& path, const std::vector<PlotPanel>& panels);

}  // namespace superncn
