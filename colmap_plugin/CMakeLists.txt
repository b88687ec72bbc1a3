# superncn_colmap_plugin: the staged pipeline of superncn_colmap_match (extract, match, refine, import), its
# features / matches files and its named configurations, over the importer, the matcher and the refinement;
# superncn_show_matches (over the database layer alone).
superncn_add_executable(NAME superncn_show_matches SRCS show_matches_main.cc LINK superncn_colmap_db CLI11::CLI11)
superncn_add_library(NAME superncn_colmap_plugin
  SRCS feature_adjustment.cc feature_files.cc match_pipeline.cc match_pipeline_flags.cc matcher_flags.cc presets.cc
  PUBLIC_LINK superncn_importer superncn_matcher superncn_refinement CLI11::CLI11)
superncn_add_test(FOLDER colmap_plugin NAME match_pipeline_test SRCS match_pipeline_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME presets_test SRCS presets_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME match_pipeline_run_test SRCS match_pipeline_run_test.cc
  LINK superncn_colmap_plugin superncn_examples TIMEOUT 300)
superncn_add_test(FOLDER colmap_plugin NAME feature_files_test SRCS feature_files_test.cc LINK superncn_colmap_plugin
  opencv_imgcodecs opencv_imgproc opencv_core TIMEOUT 300)

superncn_add_executable(NAME superncn_colmap_match SRCS superncn_colmap_match_main.cc LINK superncn_colmap_plugin CLI11::CLI11)
superncn_add_test(FOLDER colmap_plugin NAME feature_adjustment_test SRCS feature_adjustment_test.cc
  LINK superncn_colmap_plugin opencv_imgcodecs opencv_imgproc opencv_core TIMEOUT 120)
