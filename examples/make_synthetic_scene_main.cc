// superncn_make_synthetic_scene: renders the example's images.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "examples/synthetic_scene.h"
#include "util/command_main.h"

namespace superncn {

int RunMakeSyntheticScene(int argc, char** argv) {
  SyntheticSceneOptions o;
  std::string output_path;
  CLI::App app{"Render a textured non-planar synthetic scene from cameras on an arc (day and night views)."};
  app.add_option("--output_path", output_path, "Folder for the PNG images")->required();
  app.add_option("--num_views", o.num_views, "Number of views")->capture_default_str();
  app.add_option("--width", o.width, "Image width")->capture_default_str();
  app.add_option("--height", o.height, "Image height")->capture_default_str();
  app.add_option("--seed", o.seed, "Random seed")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto names = WriteSyntheticScene(RenderSyntheticScene(o), output_path);
  std::cout << "wrote " << names.size() << " images to " << output_path << "\n";
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunMakeSyntheticScene); }
