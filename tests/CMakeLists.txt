add_library(superncn_test_support STATIC test_support.cc)
target_include_directories(superncn_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(superncn_test_support PUBLIC GTest::gtest SQLite::SQLite3)
# The folders are the architecture: every include on its own floor or a lower one (README's table).
if(SUPERNCN_BUILD_TESTS)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  add_test(NAME layout/include_floors
    COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_include_floors.py ${PROJECT_SOURCE_DIR})
  set_tests_properties(layout/include_floors PROPERTIES TIMEOUT 60 LABELS unit)
  add_test(NAME layout/clang_format COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_format.sh ${PROJECT_SOURCE_DIR})
  set_tests_properties(layout/clang_format PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 LABELS unit)
endif()
if(SUPERNCN_TORCH_FREE)
  return()
endif()

# End-to-end tests with the real colmap binary and real images (label e2e; run alone with ctest -L e2e).
superncn_add_test(FOLDER tests NAME import_e2e_test SRCS import_e2e_test.cc
  LINK superncn_bench superncn_importer LABELS e2e TIMEOUT 900)
superncn_add_test(FOLDER tests NAME example_test SRCS example_test.cc LINK superncn_colmap_plugin LABELS e2e TIMEOUT 900)
superncn_add_test(FOLDER tests NAME match_e2e_test SRCS match_e2e_test.cc LINK superncn_colmap_plugin opencv_imgcodecs
  LABELS e2e TIMEOUT 900)
# The shipped model's acceptance tests (issue 4; label model, `ctest -L model` runs both): they need the trained
# weights. Both pass with the shipped defaults and run in the default suite.
superncn_add_test(FOLDER tests NAME trained_model_test SRCS trained_model_test.cc
  LINK superncn_bench LABELS "e2e;model" TIMEOUT 900)
superncn_add_test(FOLDER tests NAME trained_model_reconstruction_test SRCS trained_model_reconstruction_test.cc
  LINK superncn_colmap_plugin LABELS "e2e;model" TIMEOUT 900)
superncn_add_test(FOLDER tests NAME mapper_e2e_test SRCS mapper_e2e_test.cc LINK superncn_colmap_plugin LABELS e2e TIMEOUT 900)
superncn_add_test(FOLDER tests NAME localisation_e2e_test SRCS localisation_e2e_test.cc LINK superncn_colmap_plugin
  LABELS e2e TIMEOUT 600)
set_tests_properties(tests/localisation_e2e_test PROPERTIES PROCESSORS 2)  # the matcher's two threads
# Issue 21's regression tests: every broken promise under bad input (label e2e: the real colmap binary where it runs).
superncn_add_test(FOLDER tests NAME bad_input_e2e_test SRCS bad_input_e2e_test.cc LINK superncn_colmap_plugin
  LABELS e2e TIMEOUT 300)

# cmake --install into a fresh prefix and a program outside the tree built against it with find_package(superncn).
if(SUPERNCN_BUILD_TESTS)
  add_test(NAME tests/install_test COMMAND bash ${PROJECT_SOURCE_DIR}/tests/install/install_test.sh ${PROJECT_BINARY_DIR}
    ${PROJECT_BINARY_DIR}/install-test ${SUPERNCN_SHARED_DATA_DIR}/train/webcam/courbevoie/20131007_155702.jpg)
  set_tests_properties(tests/install_test PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77 LABELS e2e)
endif()

# The Slurm example (examples/slurm/) on a one-node Slurm that ctest fixtures start and stop, so a timeout or a
# failure still stops the daemons.
set(SUPERNCN_SLURM_TEST_DIR ${PROJECT_BINARY_DIR}/slurm-test)
if(SUPERNCN_BUILD_TESTS)
  add_test(NAME tests/slurm_start COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm/start_slurm.sh ${SUPERNCN_SLURM_TEST_DIR})
  add_test(NAME tests/slurm_stop COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm/stop_slurm.sh ${SUPERNCN_SLURM_TEST_DIR})
  add_test(NAME tests/slurm_example_test COMMAND bash ${PROJECT_SOURCE_DIR}/tests/slurm/slurm_example_test.sh
    ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${SUPERNCN_SLURM_TEST_DIR})
  set_tests_properties(tests/slurm_start PROPERTIES FIXTURES_SETUP slurm TIMEOUT 60 SKIP_RETURN_CODE 77 LABELS e2e)
  set_tests_properties(tests/slurm_stop PROPERTIES FIXTURES_CLEANUP slurm TIMEOUT 60 LABELS e2e)
  set_tests_properties(tests/slurm_example_test PROPERTIES FIXTURES_REQUIRED slurm TIMEOUT 300 SKIP_RETURN_CODE 77
    LABELS e2e)
endif()
