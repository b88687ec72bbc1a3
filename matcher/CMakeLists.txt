# The network alone (libtorch only: what the GPU trainer builds) and the matcher around it (OpenCV pre/post-processing).
superncn_add_library(NAME superncn_network
  SRCS feature_network.cc conv4d.cc neighbourhood_consensus.cc similarity.cc sparse_consensus.cc superncn_model.cc
  PUBLIC_LINK superncn_util ${TORCH_LIBRARIES}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
if(SUPERNCN_TORCH_ONLY)
  return()
endif()

superncn_add_library(NAME superncn_matcher
  SRCS coordinates.cc corner_map.cc global_descriptor.cc keypoint_adaptation.cc keypoint_map.cc local_consistency.cc cell_keypoints.cc merge.cc sift_features.cc
       superncn_matcher.cc
  PUBLIC_LINK superncn_network ${OpenCV_LIBS} ${TORCH_LIBRARIES}
  PRIVATE_LINK nlohmann_json::nlohmann_json)
target_compile_definitions(superncn_matcher PRIVATE
  SUPERNCN_MODEL_DIR="${SUPERNCN_MODEL_DIR}" SUPERNCN_SOURCE_MODEL_DIR="${PROJECT_SOURCE_DIR}/models"
  SUPERNCN_INSTALLED_MODEL_DIR="${SUPERNCN_INSTALLED_MODEL_DIR}")

superncn_add_test(FOLDER matcher NAME coordinates_test SRCS coordinates_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME feature_network_test SRCS feature_network_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME conv4d_test SRCS conv4d_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME neighbourhood_consensus_test SRCS neighbourhood_consensus_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME similarity_test SRCS similarity_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME sparse_consensus_test SRCS sparse_consensus_test.cc LINK superncn_matcher TIMEOUT 60)
superncn_add_test(FOLDER matcher NAME local_consistency_test SRCS local_consistency_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME keypoint_adaptation_test SRCS keypoint_adaptation_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME corner_map_test SRCS corner_map_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME keypoint_map_test SRCS keypoint_map_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME cell_keypoints_test SRCS cell_keypoints_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME merge_test SRCS merge_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME superncn_model_test SRCS superncn_model_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME superncn_matcher_test SRCS superncn_matcher_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME sift_features_test SRCS sift_features_test.cc LINK superncn_matcher)
superncn_add_test(FOLDER matcher NAME global_descriptor_test SRCS global_descriptor_test.cc LINK superncn_matcher TIMEOUT 60)
