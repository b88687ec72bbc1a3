cmake_minimum_required(VERSION 3.18)
project(superncn_colmap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SUPERNCN_BUILD_TESTS "Build the GoogleTest suite" ON)
# The libtorch-only build (GPU machines without OpenCV): the network, the stage-1 loop and superncn_train_packed.
option(SUPERNCN_TORCH_ONLY "Build only what needs libtorch alone (superncn_train_packed)" OFF)
# Link libtorch's CUDA libraries so --device cuda works (needs a CUDA build of libtorch, e.g. PyTorch's bundled one).
option(SUPERNCN_CUDA "Build against a CUDA libtorch" OFF)
# The sanitizer and fuzz build (scripts/fuzz.sh): clang, ASan + UBSan, the torch-free libraries (database, importer,
# pairs, image listing) with their tests, and the libFuzzer targets of fuzz/.
option(SUPERNCN_TORCH_FREE "Build only the torch-free libraries, their tests and the fuzzers (sanitizers on)" OFF)
# The Python module `superncn` (python/, pybind11): built when pybind11 is found.
option(SUPERNCN_PYTHON "Build the Python module (pybind11)" ON)
if(SUPERNCN_TORCH_ONLY)
  set(SUPERNCN_BUILD_TESTS OFF)
endif()
if(SUPERNCN_TORCH_FREE)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SUPERNCN_TORCH_FREE builds the libFuzzer targets: configure with CXX=clang++ (Debian: clang)")
  endif()
  set(SUPERNCN_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_compile_options(${SUPERNCN_SANITIZER_FLAGS} -fsanitize=fuzzer-no-link)
  add_link_options(${SUPERNCN_SANITIZER_FLAGS})
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(FindDependencies)
include(SuperncnHelpers)
if(SUPERNCN_PYTHON)
  # The static libraries are linked into the module, a shared object.
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

# The shared data folder (real images with ground truth) lies beside the checkout; tests read it from here.
set(SUPERNCN_SHARED_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data" CACHE PATH "Path of shared/data")
# Where the shipped model is found at run time without a flag.
set(SUPERNCN_INSTALLED_MODEL_DIR share/superncn/models)
set(SUPERNCN_MODEL_DIR "${CMAKE_INSTALL_PREFIX}/${SUPERNCN_INSTALLED_MODEL_DIR}")

if(SUPERNCN_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(util)
if(SUPERNCN_TORCH_ONLY)
  add_subdirectory(matcher)
  add_subdirectory(training)
  return()
endif()
if(SUPERNCN_TORCH_FREE)
  add_subdirectory(colmap_db)
  add_subdirectory(formats)
  add_subdirectory(importer)
  add_subdirectory(fuzz)
  add_subdirectory(tests)  # the test support library alone
  return()
endif()
add_subdirectory(colmap_db)
add_subdirectory(formats)
add_subdirectory(matcher)
add_subdirectory(refinement)
add_subdirectory(importer)
add_subdirectory(colmap_plugin)
add_subdirectory(bench)
add_subdirectory(examples)
add_subdirectory(training)
if(SUPERNCN_PYTHON)
  add_subdirectory(python)
endif()
install(DIRECTORY models/ DESTINATION ${SUPERNCN_INSTALLED_MODEL_DIR} FILES_MATCHING PATTERN "*.pt" PATTERN "*.md")
# The matcher facade as a CMake package: find_package(superncn) gives superncn::superncn_matcher (SuperNCNMatcher,
# matcher/superncn_matcher.h) over the network and util libraries, headers under include/superncn.
install(TARGETS superncn_util superncn_network superncn_matcher EXPORT superncnTargets ARCHIVE DESTINATION lib)
install(DIRECTORY util matcher DESTINATION include/superncn FILES_MATCHING PATTERN "*.h")
install(EXPORT superncnTargets NAMESPACE superncn:: DESTINATION lib/cmake/superncn)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/superncnConfig.cmake.in ${PROJECT_BINARY_DIR}/superncnConfig.cmake
  INSTALL_DESTINATION lib/cmake/superncn PATH_VARS SUPERNCN_INSTALLED_MODEL_DIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/superncnConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/superncnConfig.cmake ${PROJECT_BINARY_DIR}/superncnConfigVersion.cmake
  DESTINATION lib/cmake/superncn)
if(SUPERNCN_BUILD_TESTS)
  add_subdirectory(tests)
endif()
