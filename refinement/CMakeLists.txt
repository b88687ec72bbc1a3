# Featuremetric keypoint refinement (Ceres) and the tracks it works on; torch-free.
superncn_add_library(NAME superncn_refinement
  SRCS featuremetric.cc half_precision.cc keypoint_adjustment.cc tracks.cc
  PRIVATE_LINK Ceres::ceres superncn_util)

superncn_add_test(FOLDER refinement NAME tracks_test SRCS tracks_test.cc LINK superncn_refinement)
superncn_add_test(FOLDER refinement NAME featuremetric_test SRCS featuremetric_test.cc LINK superncn_refinement TIMEOUT 60)
superncn_add_test(FOLDER refinement NAME keypoint_adjustment_test SRCS keypoint_adjustment_test.cc LINK superncn_refinement TIMEOUT 60)
superncn_add_test(FOLDER refinement NAME half_precision_test SRCS half_precision_test.cc LINK superncn_refinement)
