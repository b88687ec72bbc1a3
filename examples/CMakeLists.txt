# superncn_examples: the synthetic day/night scene, and the synthetic conditions (night, fog, snow) and photometric
# distortions applied to photos, which the trainer and the evaluation share.
superncn_add_library(NAME superncn_examples SRCS synthetic_scene.cc synthetic_conditions.cc
  PUBLIC_LINK superncn_util ${OpenCV_LIBS})
superncn_add_executable(NAME superncn_make_synthetic_scene SRCS make_synthetic_scene_main.cc LINK superncn_examples superncn_util
  CLI11::CLI11)
