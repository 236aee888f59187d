# libFuzzer targets (the `fuzz` preset: clang, AddressSanitizer + UBSan). Each ctest runs one
# target for WTSIM_FUZZ_SECONDS over a scratch copy of its committed corpus (tests/fuzz/corpus/).
set(WTSIM_FUZZ_SECONDS 20 CACHE STRING "seconds each fuzz target runs in the test suite")
foreach(target canopen scenario openfast rosco eds)
  add_executable(fuzz_${target} ${target}_fuzz.cpp)
  target_link_libraries(fuzz_${target} PRIVATE wtsim_config)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz_${target}
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzer.sh $<TARGET_FILE:fuzz_${target}>
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${WTSIM_FUZZ_SECONDS})
  set_tests_properties(fuzz_${target} PROPERTIES LABELS fuzz TIMEOUT 300)
endforeach()
