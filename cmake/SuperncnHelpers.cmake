# Short helpers in the manner of COLMAP_ADD_LIBRARY / COLMAP_ADD_TEST.
set(SUPERNCN_WARNINGS -Wall -Wextra -Wno-unused-parameter)

# superncn_add_library(NAME name SRCS ... [PUBLIC_LINK ...] [PRIVATE_LINK ...])
function(superncn_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK;PRIVATE_LINK" ${ARGN})
  add_library(${ARG_NAME} STATIC ${ARG_SRCS})
  # Headers are included as "folder/x.h": from the source tree, or from include/superncn of an install.
  target_include_directories(${ARG_NAME} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                $<INSTALL_INTERFACE:include/superncn>)
  target_compile_options(${ARG_NAME} PRIVATE ${SUPERNCN_WARNINGS})
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_PUBLIC_LINK} PRIVATE ${ARG_PRIVATE_LINK})
endfunction()

# superncn_add_executable(NAME name SRCS ... LINK ...)
function(superncn_add_executable)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;LINK" ${ARGN})
  add_executable(${ARG_NAME} ${ARG_SRCS})
  target_compile_options(${ARG_NAME} PRIVATE ${SUPERNCN_WARNINGS})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LINK} ${SUPERNCN_JEMALLOC_LIBRARY})
  install(TARGETS ${ARG_NAME} RUNTIME DESTINATION bin)
endfunction()

# superncn_add_test(FOLDER folder NAME name SRCS ... LINK ... [LABELS ...] [TIMEOUT s])
# Registers the ctest "<folder>/<name>".
function(superncn_add_test)
  cmake_parse_arguments(ARG "" "FOLDER;NAME;TIMEOUT" "SRCS;LINK;LABELS" ${ARGN})
  if(NOT SUPERNCN_BUILD_TESTS)
    return()
  endif()
  set(target ${ARG_FOLDER}_${ARG_NAME})
  add_executable(${target} ${ARG_SRCS})
  target_compile_options(${target} PRIVATE ${SUPERNCN_WARNINGS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK} superncn_test_support GTest::gtest GTest::gtest_main)
  add_test(NAME ${ARG_FOLDER}/${ARG_NAME} COMMAND ${target})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 600)
  endif()
  set(labels ${ARG_LABELS})
  if(NOT labels)
    set(labels unit)
  endif()
  set_tests_properties(${ARG_FOLDER}/${ARG_NAME} PROPERTIES
    TIMEOUT ${ARG_TIMEOUT} LABELS "${labels}"
    ENVIRONMENT "SUPERNCN_SHARED_DATA_DIR=${SUPERNCN_SHARED_DATA_DIR};SUPERNCN_BINARY_DIR=${PROJECT_BINARY_DIR};SUPERNCN_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
