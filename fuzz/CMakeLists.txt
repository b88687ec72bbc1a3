# libFuzzer targets over the torch-free parsers (built by SUPERNCN_TORCH_FREE with ASan + UBSan; scripts/fuzz.sh).
# Each target's seed corpus is fuzz/corpus/<target>/; ctest replays it (label fuzz), scripts/fuzz.sh fuzzes.
function(superncn_add_fuzzer name)
  add_executable(${name} ${name}.cc)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  # Replaying the committed corpus (no fuzzing): every seed must run clean.
  add_test(NAME fuzz/${name}_corpus COMMAND ${name} -runs=0 ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz/${name}_corpus PROPERTIES TIMEOUT 120 LABELS fuzz)
endfunction()

superncn_add_fuzzer(colmap_text_fuzzer superncn_formats)
superncn_add_fuzzer(lists_fuzzer superncn_colmap_db)
superncn_add_fuzzer(hloc_h5_fuzzer superncn_formats ${HDF5_C_LIBRARIES})
target_include_directories(hloc_h5_fuzzer PRIVATE ${HDF5_C_INCLUDE_DIRS})
