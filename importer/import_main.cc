// superncn_import: brings externally produced features and matches into a COLMAP database.
#include <CLI/CLI.hpp>
#include <cstdlib>
#include <iostream>

#include "importer/import_flags.h"
#include "importer/importer.h"
#include "util/choice_flag.h"
#include "util/command_main.h"
#include "util/logging_flags.h"

namespace superncn {

int RunImportCommand(int argc, char** argv) {
  ImportOptions o;
  CLI::App app{"Import external keypoints and matches into a COLMAP database, then run COLMAP's verification."};
  AddImportFlags(&app, &o);
  AddChoiceFlag(&app, "--format", &o.format, ImportFormatChoices(), "Features and matches format", "Input");
  app.add_option("--keypoints_dir", o.keypoints_dir, "colmap_text: folder of <image name>.txt keypoint files")
      ->group("Input");
  app.add_option("--features_path", o.features_path, "hloc_h5: features.h5")->group("Input");
  app.add_option("--matches_path", o.matches_path, "colmap_text: match list; hloc_h5: matches.h5")
      ->required()
      ->group("Input");
  AddLogLevelFlags(&app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  std::cout << RunImport(o).ToString();
  return EXIT_SUCCESS;
}

}  // namespace superncn

int main(int argc, char** argv) { return superncn::RunCommandMain(argc, argv, superncn::RunImportCommand); }
