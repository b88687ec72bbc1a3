add_library(superncn_test_support STATIC test_support.cc)
target_include_directories(superncn_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(superncn_test_support PUBLIC GTest::gtest SQLite::SQLite3)
if(SUPERNCN_TORCH_FREE)
  return()
endif()

# End-to-end tests with the real colmap binary and real images (label e2e; run alone with ctest -L e2e).
superncn_add_test(FOLDER tests NAME import_e2e_test SRCS import_e2e_test.cc
  LINK superncn_bench superncn_importer LABELS e2e TIMEOUT 900)
superncn_add_test(FOLDER tests NAME example_test SRCS example_test.cc LINK superncn_colmap_plugin LABELS e2e TIMEOUT 900)
superncn_add_test(FOLDER tests NAME match_e2e_test SRCS match_e2e_test.cc LINK superncn_colmap_plugin LABELS e2e TIMEOUT 900)
# The shipped model's acceptance tests (issue 4; label model, `ctest -L model` runs both): they need the trained
# weights. Both pass with the shipped defaults and run in the default suite.
superncn_add_test(FOLDER tests NAME trained_model_test SRCS trained_model_test.cc
  LINK superncn_bench LABELS "e2e;model" TIMEOUT 900)
superncn_add_test(FOLDER tests NAME trained_model_reconstruction_test SRCS trained_model_reconstruction_test.cc
  LINK superncn_colmap_plugin LABELS "e2e;model" TIMEOUT 900)
superncn_add_test(FOLDER tests NAME mapper_e2e_test SRCS mapper_e2e_test.cc LINK superncn_colmap_plugin LABELS e2e TIMEOUT 900)
# Issue 21's regression tests: every broken promise under bad input (label e2e: the real colmap binary where it runs).
superncn_add_test(FOLDER tests NAME bad_input_e2e_test SRCS bad_input_e2e_test.cc LINK superncn_colmap_plugin
  LABELS e2e TIMEOUT 300)
