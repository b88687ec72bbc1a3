# The Python module `superncn` (pybind11) over the matcher facade and the match pipeline; tests with /usr/bin/python3
# and pytest (Debian: python3-pytest).
pybind11_add_module(superncn_python MODULE superncn_module.cc)
set_target_properties(superncn_python PROPERTIES OUTPUT_NAME superncn)
target_compile_options(superncn_python PRIVATE ${SUPERNCN_WARNINGS})
target_compile_definitions(superncn_python PRIVATE SUPERNCN_VERSION="${PROJECT_VERSION}")
target_link_libraries(superncn_python PRIVATE superncn_colmap_plugin opencv_imgproc CLI11::CLI11)
install(TARGETS superncn_python LIBRARY DESTINATION ${SUPERNCN_PYTHON_INSTALL_DIR})

if(SUPERNCN_BUILD_TESTS)
  foreach(name matcher_test pipeline_test)
    add_test(NAME python/${name}
      COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/${name}.py)
    # Two libtorch threads each: PROCESSORS keeps ctest -j 2 from running them beside another test.
    set_tests_properties(python/${name} PROPERTIES TIMEOUT 180 PROCESSORS 2 LABELS "e2e;python"
      ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;PYTHONPATH=$<TARGET_FILE_DIR:superncn_python>;SUPERNCN_SHARED_DATA_DIR=${SUPERNCN_SHARED_DATA_DIR};SUPERNCN_BINARY_DIR=${PROJECT_BINARY_DIR}")
  endforeach()
endif()
