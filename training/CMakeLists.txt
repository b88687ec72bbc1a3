superncn_add_library(NAME superncn_training
  SRCS augment.cc dataset.cc losses.cc trainer.cc domain_probe.cc
  PUBLIC_LINK superncn_matcher superncn_colmap_plugin ${OpenCV_LIBS}
  PRIVATE_LINK nlohmann_json::nlohmann_json)

superncn_add_executable(NAME superncn_train SRCS train_main.cc LINK superncn_training CLI11::CLI11)

superncn_add_test(FOLDER training NAME training_test SRCS training_test.cc LINK superncn_training)
superncn_add_executable(NAME superncn_plot_log SRCS plot_log_main.cc LINK ${OpenCV_LIBS} CLI11::CLI11)
