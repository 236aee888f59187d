# Script mode (cmake -P), run after a test program is linked in a sanitizer tree: lists the
# program's GoogleTest suites and writes a ctest file with one test for each suite,
# "SUITE.*" (--gtest_filter=SUITE.*), instead of one for each test as gtest_discover_tests does.
# Under AddressSanitizer a process takes about 0.25 s of CPU to start and to check for leaks at
# its exit: 648 tests in 116 suites. The tests of a suite then share one process, as GoogleTest
# runs them by default; the plain trees still run each test alone.
#   -D TEST_EXECUTABLE=... -D CTEST_FILE=... -D LABEL=... -D WORKING_DIR=...
foreach(var TEST_EXECUTABLE CTEST_FILE LABEL WORKING_DIR)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "gtest_suites.cmake: -D ${var}=... is required")
  endif()
endforeach()

execute_process(COMMAND "${TEST_EXECUTABLE}" --gtest_list_tests
                WORKING_DIRECTORY "${WORKING_DIR}" TIMEOUT 120
                RESULT_VARIABLE result OUTPUT_VARIABLE output ERROR_VARIABLE error)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "gtest_suites.cmake: ${TEST_EXECUTABLE} --gtest_list_tests exited "
                      "${result}:\n${output}${error}")
endif()

# --gtest_list_tests prints each suite unindented ("Suite." or "Prefix/Suite/0.  # TypeParam =
# ..."), then its tests indented by two spaces.
string(REPLACE ";" "\\;" output "${output}")
string(REPLACE "\n" ";" lines "${output}")
set(script "")
set(suite "")
set(count 0)
macro(flush_suite)
  if(NOT suite STREQUAL "")
    # The number of tests is the cost: ctest starts the largest suites first.
    string(APPEND script
      "add_test([==[${suite}.*]==] [==[${TEST_EXECUTABLE}]==] [==[--gtest_filter=${suite}.*]==])\n"
      "set_tests_properties([==[${suite}.*]==] PROPERTIES LABELS ${LABEL} COST ${count} "
      "WORKING_DIRECTORY [==[${WORKING_DIR}]==])\n")
  endif()
endmacro()
foreach(line IN LISTS lines)
  if(line MATCHES "^([^ #][^ ]*)\\.( .*)?$")
    flush_suite()
    set(suite "${CMAKE_MATCH_1}")
    set(count 0)
  elseif(line MATCHES "^  [^ ]")
    if(suite STREQUAL "")
      message(FATAL_ERROR "gtest_suites.cmake: a test before any suite in the listing of "
                          "${TEST_EXECUTABLE}: '${line}'")
    endif()
    math(EXPR count "${count} + 1")
  endif()
endforeach()
flush_suite()
if(script STREQUAL "")
  message(FATAL_ERROR "gtest_suites.cmake: ${TEST_EXECUTABLE} lists no test")
endif()
file(WRITE "${CTEST_FILE}.tmp" "${script}")
file(RENAME "${CTEST_FILE}.tmp" "${CTEST_FILE}")
