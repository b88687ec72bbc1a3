superncn_add_library(NAME superncn_bench
  SRCS classical_features.cc gms.cc opencv_export.cc
  PUBLIC_LINK superncn_importer ${OpenCV_LIBS})

superncn_add_executable(NAME superncn_opencv_features SRCS opencv_export_main.cc LINK superncn_bench CLI11::CLI11)

superncn_add_test(FOLDER bench NAME classical_features_test SRCS classical_features_test.cc LINK superncn_bench)
