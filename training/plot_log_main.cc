// superncn_plot_log: plots columns of a training CSV log (moving average) to a PNG, for the model card.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

int main(int argc, char** argv) {
  std::string csv, output, title;
  std::vector<std::string> columns;
  int window = 50;
  CLI::App app{"Plot training-log columns (moving average) to a PNG."};
  app.add_option("--csv", csv)->required();
  app.add_option("--columns", columns)->required();
  app.add_option("--output", output)->required();
  app.add_option("--title", title);
  app.add_option("--window", window)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::ifstream in(csv);
  std::string line;
  if (!std::getline(in, line)) {
    std::cerr << "error: " << csv << ": empty\n";
    return 1;
  }
  std::vector<std::string> header;
  for (std::stringstream ss(line); std::getline(ss, line, ',');) header.push_back(line);
  std::vector<int> idx;
  for (const auto& c : columns) {
    const auto it = std::find(header.begin(), header.end(), c);
    if (it == header.end()) {
      std::cerr << "error: " << csv << ": no column '" << c << "'\n";
      return 1;
    }
    idx.push_back(static_cast<int>(it - header.begin()));
  }
  std::vector<std::vector<double>> series(columns.size());
  while (std::getline(in, line)) {
    std::vector<double> row;
    for (std::stringstream ss(line); std::getline(ss, line, ',');) row.push_back(std::stod(line));
    for (size_t k = 0; k < idx.size(); ++k) series[k].push_back(row.at(idx[k]));
  }
  const int W = 900, H = 500, margin = 60;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double lo = 1e30, hi = -1e30;
  std::vector<std::vector<double>> smooth(series.size());
  for (size_t k = 0; k < series.size(); ++k) {
    double acc = 0;
    for (size_t i = 0; i < series[k].size(); ++i) {
      acc += series[k][i];
      if (i >= static_cast<size_t>(window)) acc -= series[k][i - window];
      const double v = acc / std::min<size_t>(i + 1, window);
      smooth[k].push_back(v);
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (hi <= lo) hi = lo + 1;
  const size_t n = smooth.empty() ? 0 : smooth[0].size();
  const cv::Scalar colours[] = {{200, 0, 0}, {0, 150, 0}, {0, 0, 220}, {150, 0, 150}, {0, 150, 150}, {100, 100, 100}};
  cv::rectangle(img, {margin, margin}, {W - margin, H - margin}, cv::Scalar(0, 0, 0));
  for (size_t k = 0; k < smooth.size(); ++k) {
    for (size_t i = 1; i < n; ++i) {
      auto pt = [&](size_t j) {
        return cv::Point(margin + static_cast<int>((W - 2.0 * margin) * j / std::max<size_t>(1, n - 1)),
                         H - margin - static_cast<int>((H - 2.0 * margin) * (smooth[k][j] - lo) / (hi - lo)));
      };
      cv::line(img, pt(i - 1), pt(i), colours[k % 6], 2, cv::LINE_AA);
    }
    cv::putText(img, columns[k], {W - margin - 220, margin + 20 + 22 * static_cast<int>(k)}, cv::FONT_HERSHEY_SIMPLEX,
                0.6, colours[k % 6], 2);
  }
  char buf[128];
  std::snprintf(buf, sizeof(buf), "%.3g", hi);
  cv::putText(img, buf, {5, margin + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  std::snprintf(buf, sizeof(buf), "%.3g", lo);
  cv::putText(img, buf, {5, H - margin}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  std::snprintf(buf, sizeof(buf), "step %zu", n);
  cv::putText(img, buf, {W - margin - 80, H - margin + 25}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0});
  cv::putText(img, title + " (moving average, window " + std::to_string(window) + ")", {margin, 35},
              cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 0}, 2);
  if (!cv::imwrite(output, img)) {
    std::cerr << "error: cannot write " << output << "\n";
    return 1;
  }
  return 0;
}
