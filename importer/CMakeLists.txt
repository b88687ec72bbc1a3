# superncn_importer: the one database writer (RunImport: plan, committed batches, verification, mapping) over the
# formats and the database layer; superncn_import.
superncn_add_library(NAME superncn_importer
  SRCS importer.cc import_flags.cc
  PUBLIC_LINK superncn_formats superncn_colmap_db CLI11::CLI11)

superncn_add_executable(NAME superncn_import SRCS import_main.cc LINK superncn_importer CLI11::CLI11)

superncn_add_test(FOLDER importer NAME importer_test SRCS importer_test.cc
  LINK superncn_importer opencv_imgcodecs opencv_imgproc opencv_core)
