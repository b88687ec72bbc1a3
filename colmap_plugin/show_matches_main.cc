// superncn_show_matches: one PNG of an image pair's matches from any COLMAP database (colmap_db/show_matches.h).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "colmap_db/show_matches.h"
#include "util/command_main.h"

namespace superncn {
namespace {

int Run(int argc, char** argv) {
  ShowMatchesOptions o;
  std::vector<std::string> pair;
  CLI::App app{"Draw one image pair's matches from a COLMAP database: raw matches red, verified inliers green."};
  app.add_option("--database_path", o.database_path, "COLMAP database (read only)")->required();
  app.add_option("--image_path", o.image_path, "Folder the database's image names are relative to")->required();
  app.add_option("--pair", pair, "The two image names, as stored in the database")->required()->expected(2);
  app.add_flag("--verified", o.verified_only, "Draw only the verified inlier matches");
  app.add_option("--max_side", o.max_side, "Long side of each image in the picture")->capture_default_str();
  app.add_option("--max_lines", o.max_lines, "Draw at most this many matches, an even subset (0: all)")
      ->capture_default_str();
  app.add_option("--output", o.output_path, "PNG to write")->required();
  CLI11_PARSE(app, argc, argv);
  o.image_name1 = pair[0];
  o.image_name2 = pair[1];
  const ShowMatchesSummary s = ShowMatches(o);
  std::printf("%s: %d x %d keypoints, %d matches, %s\n", o.output_path.c_str(), s.num_keypoints1, s.num_keypoints2,
              s.num_matches,
              s.num_inliers < 0 ? "no two-view geometry" : (std::to_string(s.num_inliers) + " verified").c_str());
  return EXIT_SUCCESS;
}

}  // namespace
}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::Run); }
