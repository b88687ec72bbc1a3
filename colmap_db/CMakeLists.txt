# superncn_colmap_db: the database layer at the bottom floor beside util/: the COLMAP database (SQLite), its types
# and batched transactions, image reading and listing as COLMAP's reader does it, pairs, the writer lock, the colmap
# binary and the checks before the first write, a picture of one pair's matches. Torch-free, so the sanitizer and
# fuzz build (SUPERNCN_TORCH_FREE) takes it.
superncn_add_library(NAME superncn_colmap_db
  SRCS types.cc database.cc writer_lock.cc image_integrity.cc image_reader.cc colmap_runner.cc
       batched_transaction.cc pairs.cc show_matches.cc
  PUBLIC_LINK superncn_util SQLite::SQLite3 opencv_core
  PRIVATE_LINK opencv_imgcodecs opencv_imgproc PkgConfig::LIBEXIF JPEG::JPEG)

superncn_add_test(FOLDER colmap_db NAME database_test SRCS database_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_db NAME batched_transaction_test SRCS batched_transaction_test.cc
  LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_db NAME types_test SRCS types_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_db NAME image_reader_test SRCS image_reader_test.cc
  LINK superncn_colmap_db opencv_imgcodecs opencv_core)
superncn_add_test(FOLDER colmap_db NAME image_integrity_test SRCS image_integrity_test.cc
  LINK superncn_colmap_db JPEG::JPEG opencv_core)
superncn_add_test(FOLDER colmap_db NAME colmap_runner_test SRCS colmap_runner_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_db NAME pairs_test SRCS pairs_test.cc LINK superncn_colmap_db)
superncn_add_test(FOLDER colmap_db NAME show_matches_test SRCS show_matches_test.cc LINK superncn_colmap_db
  opencv_imgcodecs opencv_core TIMEOUT 60)
