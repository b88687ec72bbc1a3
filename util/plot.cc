#include "util/plot.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <stdexcept>

#include "util/subprocess.h"

namespace superncn {
namespace {

namespace fs = std::filesystem;

// A CSV field: quoted, quotes doubled (titles hold commas).
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

}  // namespace

std::string PlotScriptPath() {
  const char* env = std::getenv("SUPERNCN_PLOT_SCRIPT");
  if (env && *env) return env;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = exe.parent_path() / ".." / "share" / "superncn" / "plot_csv.py";
    if (fs::is_regular_file(installed)) return installed.string();
  }
  return SUPERNCN_SOURCE_PLOT_SCRIPT;
}

void WritePlot(const std::string& path, const std::vector<PlotPanel>& panels) {
  if (panels.empty()) throw std::invalid_argument(path + ": nothing to plot");
  const std::string csv = fs::path(path).replace_extension(".plot.csv").string();
  {
    std::ofstream out(csv);
    out << std::setprecision(std::numeric_limits<double>::max_digits10);
    out << "panel,title,x_label,y_label,y_min,y_max,series,x,y\n";
    for (size_t p = 0; p < panels.size(); ++p) {
      const PlotPanel& panel = panels[p];
      for (const PlotSeries& s : panel.series) {
        if (s.x.size() != s.y.size())
          throw std::invalid_argument(path + ": series '" + s.label + "' has x and y of other lengths");
        for (size_t i = 0; i < s.x.size(); ++i) {
          out << p << ',' << Quoted(panel.title) << ',' << Quoted(panel.x_label) << ',' << Quoted(panel.y_label) << ','
              << panel.y_min << ',' << panel.y_max << ',' << Quoted(s.label) << ',' << s.x[i] << ',' << s.y[i] << '\n';
        }
      }
    }
    if (!out.flush()) throw std::runtime_error(csv + ": cannot write the plot's data");
  }
  const ProcessResult r = RunProcess({"/usr/bin/python3", PlotScriptPath(), "panels", csv, path});
  if (r.exit_code != 0) throw std::runtime_error(path + ": plotting failed: " + r.Tail(5));
}

}  // namespace superncn
