superncn_add_library(NAME superncn_examples SRCS synthetic_scene.cc PUBLIC_LINK ${OpenCV_LIBS})
superncn_add_executable(NAME superncn_make_synthetic_scene SRCS make_synthetic_scene_main.cc LINK superncn_examples superncn_util
  CLI11::CLI11)
