# superncn_colmap_db: the database layer, image reading and listing, pairs, the writer lock and the colmap binary;
# torch-free, so the sanitizer and fuzz build (SUPERNCN_TORCH_FREE) takes it alone. superncn_colmap_plugin adds the
# match pipeline over the matcher.
superncn_add_library(NAME superncn_colmap_db
  SRCS types.cc database.cc writer_lock.cc image_integrity.cc image_reader.cc colmap_runner.cc
       batched_transaction.cc pairs.cc show_matches.cc
  PUBLIC_LINK superncn_util SQLite::SQLite3 opencv_core
  PRIVATE_LINK opencv_imgcodecs opencv_imgproc PkgConfig::LIBEXIF JPEG::JPEG)

superncn_add_test(FOLDER colmap_plugin NAME database_test SRCS database_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_plugin NAME batched_transaction_test SRCS batched_transaction_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_plugin NAME types_test SRCS types_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_plugin NAME image_reader_test SRCS image_reader_test.cc LINK superncn_colmap_db opencv_imgcodecs opencv_core)
superncn_add_test(FOLDER colmap_plugin NAME image_integrity_test SRCS image_integrity_test.cc LINK superncn_colmap_db JPEG::JPEG opencv_core)
superncn_add_test(FOLDER colmap_plugin NAME colmap_runner_test SRCS colmap_runner_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_plugin NAME pairs_test SRCS pairs_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_plugin NAME show_matches_test SRCS show_matches_test.cc LINK superncn_colmap_db
  opencv_imgcodecs opencv_core TIMEOUT 60)
superncn_add_executable(NAME superncn_show_matches SRCS show_matches_main.cc LINK superncn_colmap_db CLI11::CLI11)
if(SUPERNCN_TORCH_FREE)
  return()
endif()

# The pipeline's stages need the importer (its HDF5 layer and the one database writer), which is added before this
# folder.
superncn_add_library(NAME superncn_colmap_plugin
  SRCS feature_files.cc keypoint_refinement.cc match_pipeline.cc match_pipeline_flags.cc presets.cc
  PUBLIC_LINK superncn_colmap_db superncn_importer superncn_matcher superncn_refinement CLI11::CLI11)
superncn_add_test(FOLDER colmap_plugin NAME match_pipeline_test SRCS match_pipeline_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME presets_test SRCS presets_test.cc LINK superncn_colmap_plugin)
superncn_add_test(FOLDER colmap_plugin NAME match_pipeline_run_test SRCS match_pipeline_run_test.cc
  LINK superncn_colmap_plugin superncn_examples TIMEOUT 300)
superncn_add_test(FOLDER colmap_plugin NAME feature_files_test SRCS feature_files_test.cc LINK superncn_colmap_plugin
  opencv_imgcodecs opencv_imgproc opencv_core TIMEOUT 300)

superncn_add_executable(NAME superncn_colmap_match SRCS superncn_colmap_match_main.cc LINK superncn_colmap_plugin CLI11::CLI11)
superncn_add_test(FOLDER colmap_plugin NAME keypoint_refinement_test SRCS keypoint_refinement_test.cc
  LINK superncn_colmap_plugin opencv_imgcodecs opencv_imgproc opencv_core TIMEOUT 120)
