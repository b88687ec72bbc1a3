superncn_add_library(NAME superncn_importer
  SRCS import_data.cc h5_file.cc colmap_text_format.cc hloc_h5_format.cc importer.cc import_flags.cc shards.cc
  PUBLIC_LINK superncn_colmap_db ${HDF5_C_LIBRARIES} CLI11::CLI11)
target_include_directories(superncn_importer PUBLIC ${HDF5_C_INCLUDE_DIRS})

superncn_add_executable(NAME superncn_import SRCS import_main.cc LINK superncn_importer CLI11::CLI11)

superncn_add_test(FOLDER importer NAME colmap_text_format_test SRCS colmap_text_format_test.cc LINK superncn_importer)
superncn_add_test(FOLDER importer NAME hloc_h5_format_test SRCS hloc_h5_format_test.cc
  LINK superncn_importer ${HDF5_C_LIBRARIES})
if(TARGET importer_hloc_h5_format_test)
  target_include_directories(importer_hloc_h5_format_test PRIVATE ${HDF5_C_INCLUDE_DIRS})
endif()
superncn_add_test(FOLDER importer NAME importer_test SRCS importer_test.cc LINK superncn_importer opencv_imgcodecs opencv_imgproc opencv_core)
superncn_add_test(FOLDER importer NAME shards_test SRCS shards_test.cc LINK superncn_importer TIMEOUT 60)
