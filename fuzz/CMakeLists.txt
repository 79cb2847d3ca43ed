# libFuzzer targets (clang, -DPOMONA_BUILD_FUZZ=ON): one per file reader, the ONNX model
# loader, and the whole per-frame pipeline. scripts/fuzz.sh runs each for a bounded time from
# its seed corpus in fuzz/corpus/<name>/; ctest replays every seed (and every regression input
# in fuzz/regressions/<name>/) once, so a finding stays fixed.
set(_readers pcd frame_dir detections_json results_json poses_csv board_yaml handeye_yaml
             pipeline_config arm_pairs arm_yaml)
set(_targets)
foreach(r ${_readers})
  add_executable(fuzz_${r} fuzz_reader.cpp)
  target_compile_definitions(fuzz_${r} PRIVATE POMONA_FUZZ_READER="${r}")
  list(APPEND _targets fuzz_${r})
endforeach()
add_executable(fuzz_onnx_model fuzz_onnx_model.cpp)
add_executable(fuzz_pipeline fuzz_pipeline.cpp)
list(APPEND _targets fuzz_onnx_model fuzz_pipeline)
foreach(t ${_targets})
  target_link_libraries(${t} PRIVATE pomona::pomona)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer)
  string(REPLACE "fuzz_" "" name ${t})
  set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  if(BUILD_TESTING OR POMONA_BUILD_TESTS)
    add_test(NAME ${t}_corpus COMMAND ${t} -runs=0 ${dirs})
    set_tests_properties(${t}_corpus PROPERTIES TIMEOUT 300)
  endif()
endforeach()
