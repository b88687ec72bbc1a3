superncn_add_library(NAME superncn_bench
  SRCS classical_features.cc gms.cc opencv_export.cc homography_eval.cc pose_eval.cc eval_method.cc
       reconstruction_eval.cc retrieval_eval.cc correspondence_eval.cc
  PUBLIC_LINK superncn_importer superncn_matcher superncn_colmap_plugin superncn_refinement superncn_examples
  Eigen3::Eigen ${OpenCV_LIBS})

superncn_add_executable(NAME superncn_opencv_features SRCS opencv_export_main.cc LINK superncn_bench CLI11::CLI11)
superncn_add_executable(NAME superncn_pair_benchmark SRCS pair_benchmark_main.cc LINK superncn_colmap_plugin superncn_matcher CLI11::CLI11)
superncn_add_executable(NAME superncn_consensus_agreement SRCS consensus_agreement_main.cc
  LINK superncn_matcher superncn_colmap_db CLI11::CLI11)
superncn_add_executable(NAME superncn_homography_eval SRCS homography_eval_main.cc LINK superncn_bench CLI11::CLI11)
superncn_add_executable(NAME superncn_eval SRCS eval_main.cc LINK superncn_bench CLI11::CLI11)
superncn_add_executable(NAME superncn_retrieval_eval SRCS retrieval_eval_main.cc LINK superncn_bench CLI11::CLI11)
superncn_add_executable(NAME superncn_multiview_eval SRCS multiview_eval_main.cc LINK superncn_bench CLI11::CLI11)
superncn_add_executable(NAME superncn_correspondence_eval SRCS correspondence_eval_main.cc LINK superncn_bench CLI11::CLI11)

superncn_add_test(FOLDER bench NAME classical_features_test SRCS classical_features_test.cc LINK superncn_bench)
superncn_add_test(FOLDER bench NAME correspondence_eval_test SRCS correspondence_eval_test.cc LINK superncn_bench superncn_test_support)
superncn_add_test(FOLDER bench NAME homography_eval_test SRCS homography_eval_test.cc LINK superncn_bench superncn_test_support)
superncn_add_test(FOLDER bench NAME pose_eval_test SRCS pose_eval_test.cc LINK superncn_bench superncn_test_support)
superncn_add_test(FOLDER bench NAME reconstruction_eval_test SRCS reconstruction_eval_test.cc LINK superncn_bench superncn_test_support)
superncn_add_test(FOLDER bench NAME retrieval_eval_test SRCS retrieval_eval_test.cc LINK superncn_bench TIMEOUT 60)
