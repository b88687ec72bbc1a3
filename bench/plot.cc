#include "bench/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace superncn {

void WritePlot(const std::string& path, const std::vector<PlotPanel>& panels) {
  if (panels.empty()) throw std::invalid_argument(path + ": nothing to plot");
  const int panel_w = 520, panel_h = 400, margin = 60, legend_h = 30;
  const cv::Scalar colours[] = {{200, 0, 0},   {0, 140, 0},   {0, 0, 220},  {160, 0, 160},
                                {0, 140, 160}, {90, 90, 90},  {0, 110, 255}, {140, 90, 0}};
  size_t num_series = 0;
  for (const auto& p : panels) num_series = std::max(num_series, p.series.size());
  const int width = panel_w * static_cast<int>(panels.size()), legend_w = 260;
  const int per_row = std::max(1, width / legend_w);  // legend entries that fit side by side
  const int legend_rows = static_cast<int>((num_series + per_row - 1) / per_row);
  cv::Mat img(panel_h + legend_h * legend_rows + 10, width, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  for (size_t k = 0; k < panels.size(); ++k) {
    const PlotPanel& p = panels[k];
    const int x0 = static_cast<int>(k) * panel_w + margin, x1 = (static_cast<int>(k) + 1) * panel_w - 20;
    const int y0 = 50, y1 = panel_h - 50;
    double lo = 1e300, hi = -1e300;
    for (const auto& s : p.series) {
      for (double x : s.x) {
        if (std::isfinite(x)) lo = std::min(lo, x), hi = std::max(hi, x);
      }
    }
    if (!(hi > lo)) lo = 0, hi = 1;
    auto px = [&](double x, double y) {
      const double ty = std::clamp((y - p.y_min) / (p.y_max - p.y_min), 0.0, 1.0);
      return cv::Point(x0 + static_cast<int>((x1 - x0) * (x - lo) / (hi - lo)), y1 - static_cast<int>((y1 - y0) * ty));
    };
    cv::rectangle(img, {x0, y0}, {x1, y1}, cv::Scalar(0, 0, 0));
    char buf[64];
    for (int t = 0; t <= 4; ++t) {
      const double y = p.y_min + (p.y_max - p.y_min) * t / 4, x = lo + (hi - lo) * t / 4;
      cv::line(img, px(lo, y), px(hi, y), cv::Scalar(225, 225, 225));
      std::snprintf(buf, sizeof(buf), "%.2g", y);
      cv::putText(img, buf, px(lo, y) + cv::Point(-45, 5), font, 0.45, {0, 0, 0});
      std::snprintf(buf, sizeof(buf), "%.3g", x);
      cv::putText(img, buf, px(x, p.y_min) + cv::Point(-12, 18), font, 0.45, {0, 0, 0});
    }
    cv::putText(img, p.title, {x0, 22}, font, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, p.x_label, {x0 + (x1 - x0) / 2 - 60, y1 + 38}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
    cv::putText(img, p.y_label, {x0 - 55, y0 - 8}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
    for (size_t s = 0; s < p.series.size(); ++s) {
      const auto& series = p.series[s];
      const cv::Scalar c = colours[s % 8];
      cv::Point prev(-1, -1);
      for (size_t i = 0; i < series.x.size() && i < series.y.size(); ++i) {
        if (!std::isfinite(series.x[i]) || !std::isfinite(series.y[i])) continue;
        const cv::Point q = px(series.x[i], series.y[i]);
        if (prev.x >= 0) cv::line(img, prev, q, c, 2, cv::LINE_AA);
        cv::circle(img, q, 3, c, cv::FILLED, cv::LINE_AA);
        prev = q;
      }
    }
  }
  const PlotPanel& first = panels.front();
  for (size_t s = 0; s < first.series.size(); ++s) {
    const cv::Point at(20 + static_cast<int>(s % per_row) * legend_w, panel_h + 15 + legend_h * static_cast<int>(s / per_row));
    cv::line(img, at, at + cv::Point(30, 0), colours[s % 8], 3);
    cv::putText(img, first.series[s].label, at + cv::Point(38, 5), font, 0.5, colours[s % 8], 1, cv::LINE_AA);
  }
  if (!cv::imwrite(path, img)) throw std::runtime_error(path + ": cannot write the plot");
}

}  // namespace superncn
