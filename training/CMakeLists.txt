# superncn_training_core needs libtorch only (the GPU trainer builds just this); superncn_training adds the OpenCV
# data pipeline, the NC stage and the domain probe.
superncn_add_library(NAME superncn_training_core
  SRCS dataset_options.cc losses.cc stage1.cc stage1_flags.cc tensor_augment.cc
       packed_set.cc
  PUBLIC_LINK superncn_network nlohmann_json::nlohmann_json CLI11::CLI11)
superncn_add_executable(NAME superncn_train_packed SRCS train_packed_main.cc LINK superncn_training_core)
if(SUPERNCN_TORCH_ONLY)
  return()
endif()

superncn_add_library(NAME superncn_training
  SRCS dataset.cc trainer.cc domain_probe.cc keypoint_distillation.cc
  PUBLIC_LINK superncn_training_core superncn_matcher superncn_formats superncn_examples ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)

superncn_add_executable(NAME superncn_train SRCS train_main.cc LINK superncn_training CLI11::CLI11)

superncn_add_test(FOLDER training NAME training_test SRCS training_test.cc LINK superncn_training)
superncn_add_test(FOLDER training NAME domain_probe_test SRCS domain_probe_test.cc LINK superncn_training TIMEOUT 120)
superncn_add_test(FOLDER training NAME epipolar_test SRCS epipolar_test.cc LINK superncn_training_core TIMEOUT 60)
superncn_add_test(FOLDER training NAME packed_training_test SRCS packed_training_test.cc LINK superncn_training)
superncn_add_test(FOLDER training NAME keypoint_distillation_test SRCS keypoint_distillation_test.cc
  LINK superncn_training TIMEOUT 120)
