superncn_add_library(NAME superncn_colmap_plugin
  SRCS types.cc database.cc image_reader.cc subprocess.cc colmap_runner.cc batched_transaction.cc pairs.cc progress.cc match_pipeline.cc
  PUBLIC_LINK SQLite::SQLite3 superncn_matcher
  PRIVATE_LINK opencv_imgcodecs opencv_core PkgConfig::LIBEXIF)

superncn_add_test(FOLDER colmap_plugin NAME database_test SRCS database_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME image_reader_test SRCS image_reader_test.cc LINK superncn_colmap_plugin opencv_imgcodecs opencv_core)
superncn_add_test(FOLDER colmap_plugin NAME colmap_runner_test SRCS colmap_runner_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME pairs_test SRCS pairs_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME match_pipeline_test SRCS match_pipeline_test.cc LINK superncn_colmap_plugin)

superncn_add_executable(NAME superncn_colmap_match SRCS superncn_colmap_match_main.cc LINK superncn_colmap_plugin CLI11::CLI11)
