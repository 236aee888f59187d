find_package(GTest REQUIRED)
include(GoogleTest)

# The tests' own code (fixtures, rigs, assertions) is compiled with -Og -g1 whatever the preset:
# about a third of the time of -O2 -g (4.5 s against 13.9 s of CPU for canopen_master_test.cpp),
# with line tables for a failure's backtrace. The code under test, in the libraries and programs,
# keeps the preset's flags.
#
# The test programs are unity builds, 8 sources to a compilation: GoogleTest's, Eigen's and the
# layers' headers are then parsed once for 8 files, not once for each (the unit tests' objects:
# 6.9 s against 26 s for 8 of them). Names the files share are defined once, in support/common.hpp.
function(wtsim_test_code target)
  target_compile_options(${target} PRIVATE -Og -g1)
  set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
endfunction()

# The GoogleTest programs' tests for ctest: one ctest test for each GoogleTest test in the plain
# trees (gtest_discover_tests); in a sanitizer tree, one for each suite, "SUITE.*"
# (tests/gtest_suites.cmake says why).
function(wtsim_gtest_tests target label)
  if(NOT WTSIM_SANITIZE)
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
    return()
  endif()
  set(ctest_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_suites.cmake)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -D TEST_EXECUTABLE=$<TARGET_FILE:${target}> -D CTEST_FILE=${ctest_file}
            -D LABEL=${label} -D WORKING_DIR=${CMAKE_CURRENT_BINARY_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/gtest_suites.cmake
    BYPRODUCTS ${ctest_file} VERBATIM)
  # Read by ctest; until the program is built, a test that says so fails.
  set(include_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_suites_include.cmake)
  file(WRITE ${include_file}
    "if(EXISTS [==[${ctest_file}]==])\n  include([==[${ctest_file}]==])\nelse()\n"
    "  add_test(${target}_NOT_BUILT ${target}_NOT_BUILT)\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${include_file})
endfunction()

add_library(wtsim_test_support STATIC support/alloc_counter.cpp)
target_include_directories(wtsim_test_support PUBLIC support)
wtsim_test_code(wtsim_test_support)

add_executable(wtsim_unit_tests
  unit/transfer_function_test.cpp
  unit/iir_filter_test.cpp
  unit/design_test.cpp
  unit/plant_test.cpp
  unit/strategy_test.cpp
  unit/analysis_test.cpp
  unit/aero_test.cpp
  unit/wind_test.cpp
  unit/scenario_test.cpp
  unit/bus_test.cpp
  unit/emulator_test.cpp
  unit/bench_nodes_test.cpp
  unit/protection_test.cpp
  unit/rt_test.cpp
  unit/histogram_test.cpp
  unit/watchdog_gate_test.cpp
  unit/canopen_od_test.cpp
  unit/canopen_sdo_test.cpp
  unit/canopen_pdo_test.cpp
  unit/canopen_eds_test.cpp
  unit/canopen_nmt_test.cpp
  unit/canopen_heartbeat_test.cpp
  unit/canopen_emcy_test.cpp
  unit/canopen_402_test.cpp
  unit/canopen_drive_device_test.cpp
  unit/canopen_master_test.cpp
  unit/canopen_spin_up_test.cpp
  unit/canopen_published_eds_test.cpp
  unit/canopen_eds_reader_test.cpp
  unit/canopen_speed_loop_test.cpp
  unit/drive_file_test.cpp
  unit/drive_twin_test.cpp
  unit/drive_draft_test.cpp
  unit/canopen_probe_test.cpp
  unit/identify_test.cpp
  unit/recursive_identify_test.cpp
  unit/excitation_test.cpp
  unit/self_tuning_test.cpp
  unit/preview_test.cpp
  unit/canopen_candump_test.cpp
  unit/canopen_receive_ids_test.cpp
  unit/telemetry_samples_test.cpp
  unit/deviation_table_test.cpp
  unit/run_log_test.cpp
  unit/identification_output_test.cpp
  unit/turbine_control_test.cpp
  unit/discon_test.cpp
)
# The project's own Bladed-style (DISCON) turbine controller, and a library without the entry
# point: loaded by the DISCON tests with dlopen.
add_library(wtsim_discon_test MODULE support/discon_test_controller.cpp)
add_library(wtsim_no_discon MODULE support/no_discon.cpp)
target_compile_definitions(wtsim_unit_tests PRIVATE WTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  WTSIM_DISCON_TEST_LIB="$<TARGET_FILE:wtsim_discon_test>"
  WTSIM_NO_DISCON_LIB="$<TARGET_FILE:wtsim_no_discon>")
add_dependencies(wtsim_unit_tests wtsim_discon_test wtsim_no_discon)
wtsim_test_code(wtsim_unit_tests)
# Its own EDS reader, written from CiA 306 apart from canopen::Eds, has the same names.
set_source_files_properties(unit/canopen_published_eds_test.cpp PROPERTIES
                            SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(wtsim_unit_tests PRIVATE wtsim_config wtsim_ident wtsim_socketcan wtsim_rt
                      wtsim_canopen wtsim_discon wtsim_test_support GTest::gmock
                      GTest::gtest_main)
# The operator page's data (built with the real-time programs).
if(TARGET wtsim_web)
  target_sources(wtsim_unit_tests PRIVATE unit/web_live_test.cpp)
  target_link_libraries(wtsim_unit_tests PRIVATE wtsim_web)
endif()
wtsim_gtest_tests(wtsim_unit_tests unit)

# The emulated drive's EDS as the device itself writes it (canopen::DriveDevice::write_eds): how
# config/can/wtsim-drive.eds, the published and reviewed EDS, is regenerated (by hand; the build
# never writes into the source tree). The unit test canopen_published_eds_test holds the
# published file against the device.
add_executable(wtsim_write_drive_eds support/write_drive_eds.cpp)
target_link_libraries(wtsim_write_drive_eds PRIVATE wtsim_config)

add_executable(wtsim_integration_tests
  integration/analyze_cli_test.cpp
  integration/simulate_cli_test.cpp
  integration/offline_bench_test.cpp
  integration/campaign_test.cpp
  integration/cycle_test.cpp
  integration/canopen_session_test.cpp
  integration/identify_cli_test.cpp
  integration/drive_cli_test.cpp
  integration/recursive_identify_bench_test.cpp
  integration/self_tuning_acceptance_test.cpp
  integration/turbine_envelope_test.cpp
)
wtsim_test_code(wtsim_integration_tests)
target_link_libraries(wtsim_integration_tests PRIVATE wtsim_campaign wtsim_ident wtsim_test_support
                      GTest::gmock GTest::gtest_main nlohmann_json::nlohmann_json)
# wtsim identify's candump log: a CANopen session over a known two-tap plant.
add_executable(wtsim_canopen_plant_log support/canopen_plant_log.cpp)
target_link_libraries(wtsim_canopen_plant_log PRIVATE wtsim_config)
target_compile_definitions(wtsim_integration_tests PRIVATE
  WTSIM_BIN="$<TARGET_FILE:wtsim>" WTSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  WTSIM_DISCON_TEST_LIB="$<TARGET_FILE:wtsim_discon_test>"
  WTSIM_PLANT_LOG_BIN="$<TARGET_FILE:wtsim_canopen_plant_log>")
add_dependencies(wtsim_integration_tests wtsim wtsim_canopen_plant_log wtsim_discon_test)
# The operator page's server over real sockets (built with the real-time programs).
if(TARGET wtsim_web)
  target_sources(wtsim_integration_tests PRIVATE integration/web_server_test.cpp)
  target_link_libraries(wtsim_integration_tests PRIVATE wtsim_web)
  target_compile_definitions(wtsim_integration_tests PRIVATE
                             WTSIM_DYGRAPHS_DIR="${WTSIM_DYGRAPHS_DIR}")
endif()
wtsim_gtest_tests(wtsim_integration_tests integration)

# The plain trees: no sanitizer, no fuzzing flags. The tests that run nothing this tree builds
# (no program, library or generated file of it) are defined in them only: a sanitizer tree would
# run the same command on the same files a second time.
if(NOT WTSIM_SANITIZE AND NOT WTSIM_FUZZ)
  set(WTSIM_PLAIN_TREE ON)
endif()

# clang-format applied to every C++ source: fails when a file is not formatted.
find_program(CLANG_FORMAT clang-format REQUIRED)
file(GLOB_RECURSE WTSIM_FORMATTED_SOURCES CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/include/*.hpp ${PROJECT_SOURCE_DIR}/src/*.cpp
  ${PROJECT_SOURCE_DIR}/src/*.hpp ${PROJECT_SOURCE_DIR}/tests/*.cpp
  ${PROJECT_SOURCE_DIR}/tests/*.hpp ${PROJECT_SOURCE_DIR}/benchmarks/*.cpp)
if(WTSIM_PLAIN_TREE)
  add_test(NAME clang_format_applied
           COMMAND ${CLANG_FORMAT} --dry-run --Werror ${WTSIM_FORMATTED_SOURCES})
endif()

# clang-tidy with the committed .clang-tidy, clean on every source (the plain trees only: the
# sanitizer and fuzz flags are not what the checks should judge).
if(WTSIM_PLAIN_TREE)
  add_test(NAME clang_tidy_clean
           COMMAND ${PROJECT_SOURCE_DIR}/tools/run-clang-tidy ${CMAKE_BINARY_DIR})
  # The longest of the tests outside the VMs: started first.
  set_tests_properties(clang_tidy_clean PROPERTIES LABELS lint TIMEOUT 1800 COST 1000
                       RESOURCE_LOCK build_tree)
endif()

# NREL's ROSCO (a DISCON library we did not write) built from ../shared/third_party/rosco/ with
# gfortran and run on the 5-MW case; skipped with its reason when that source is absent.
add_test(NAME discon_rosco_nrel5mw
         COMMAND ${PROJECT_SOURCE_DIR}/tests/rosco/run_rosco.sh ${CMAKE_BINARY_DIR})
set_tests_properties(discon_rosco_nrel5mw PROPERTIES LABELS integration SKIP_RETURN_CODE 77
                     TIMEOUT 600 COST 50)

# End-to-end: the real pair on a real vcan0, inside the VM harness (every run), and directly on
# the host when its kernel has vcan (skipped, with the reason printed, otherwise).
add_test(NAME e2e_vcan_pair_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_pair_vm.sh ${CMAKE_BINARY_DIR})
add_test(NAME e2e_vcan_pair_host
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_pair_vm.sh ${CMAKE_BINARY_DIR} --host)
# The same scenes on Debian's PREEMPT_RT kernel (vm-run --kernel rt; uname -v checked first).
add_test(NAME e2e_vcan_pair_vm_rt
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_pair_vm.sh ${CMAKE_BINARY_DIR} --kernel rt)
set_tests_properties(e2e_vcan_pair_vm e2e_vcan_pair_vm_rt e2e_vcan_pair_host PROPERTIES
  LABELS e2e TIMEOUT 1500 SKIP_RETURN_CODE 77 COST 120)
# The pair at SCHED_FIFO under load (a hog per CPU, a CAN flood on 0x555, the telemetry reader
# stopped for 2 s so the ring overflows), cyclictest alongside; on both kernels.
foreach(kernel stock rt)
  add_test(NAME e2e_load_vm_${kernel}
           COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_load_vm.sh ${CMAKE_BINARY_DIR} --kernel ${kernel})
  # Its guest keeps both of its virtual CPUs (two host threads) busy: it counts as two of the VM
  # lane's slots, and the two kernels' runs take turns.
  set_tests_properties(e2e_load_vm_${kernel} PROPERTIES LABELS e2e TIMEOUT 900 PROCESSORS 2
                       RESOURCE_LOCK vm_guest_load COST 70)
endforeach()
# The emulated drive driven by a CANopen master that is not wtsim's controller: plain cansend
# NMT, SDO, SYNC and RPDO frames (tests/e2e/third_party_master.sh) by the EDS's standard
# sequence, checked from the candump log against the EDS and the DBC (check_third_party.py).
add_test(NAME e2e_third_party_master_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_third_party_vm.sh ${CMAKE_BINARY_DIR})
set_tests_properties(e2e_third_party_master_vm PROPERTIES LABELS e2e TIMEOUT 900 COST 60)
# Commissioning from the drive itself: wtsim drive probe of the emulator's two drives (SDO uploads
# only, checked frame by frame in the bus log), then wtsim-controller on the probed drive files to
# its clean stop (tests/e2e/probe_in_vm.sh, check_probe.py).
add_test(NAME e2e_drive_probe_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_probe_vm.sh ${CMAKE_BINARY_DIR})
set_tests_properties(e2e_drive_probe_vm PROPERTIES LABELS e2e TIMEOUT 900 COST 60)
# The identification on the real pair: the emulator's plant mismatched against the design;
# wtsim-controller --identify and wtsim identify on its telemetry agree with the plant, and
# compensation.design identified redesigns the loop (check_identify.py).
add_test(NAME e2e_identify_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_identify_vm.sh ${CMAKE_BINARY_DIR})
set_tests_properties(e2e_identify_vm PROPERTIES LABELS e2e TIMEOUT 900 COST 90)
# NREL's 5-MW in region 3 on the real pair, its controller the project's DISCON test library
# (copied into the VM): completes, pitches, and its call's time is in the summary and on the
# operator page's status (check_turbine.py).
add_test(NAME e2e_turbine_region3_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_turbine_vm.sh ${CMAKE_BINARY_DIR}
                 $<TARGET_FILE:wtsim_discon_test>)
set_tests_properties(e2e_turbine_region3_vm PROPERTIES LABELS e2e TIMEOUT 900 COST 60)
# compensation.preview on the real pair: a recorded wind file replayed at M = 10 with and without
# preview by a real-time campaign, beside the same runs offline (check_preview.py).
add_test(NAME e2e_preview_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_preview_vm.sh ${CMAKE_BINARY_DIR})
set_tests_properties(e2e_preview_vm PROPERTIES LABELS e2e TIMEOUT 1200 COST 150)
# A YAML campaign on the real pair (wtsim campaign --realtime --emulator): three runs of 20 s,
# stopped in the second and resumed without redoing the first, one tripping as expected, the
# report's real-time table and prediction error; then config/campaigns/bench-acceptance.yaml
# (230 s of runs) from rest, one run after another, against one emulator up throughout
# (check_campaign.py).
add_test(NAME e2e_realtime_campaign_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_campaign_vm.sh ${CMAKE_BINARY_DIR})
set_tests_properties(e2e_realtime_campaign_vm PROPERTIES LABELS e2e TIMEOUT 1500 COST 400)
# The live operator page (wtsim-controller --http) on the real pair in the VM, from headless
# chromium on the host through vm-run --forward: five clients, hostile ones, the trip on the page;
# the loop's latency with and without the clients reported (run_live_page_vm.py).
add_test(NAME e2e_live_page_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/run_live_page_vm.py ${CMAKE_BINARY_DIR}
                 --out ${CMAKE_BINARY_DIR}/tests/artefacts/live-page)
# Five headless chromium on the host beside the VM: two of the VM lane's slots.
set_tests_properties(e2e_live_page_vm PROPERTIES LABELS e2e TIMEOUT 1200 PROCESSORS 2 COST 300)
# The headless chromium driver's own test, and wtsim view's pages in it (screenshots kept in
# tests/artefacts of the build tree).
if(WTSIM_PLAIN_TREE)
  add_test(NAME web_browser_driver COMMAND ${PROJECT_SOURCE_DIR}/tests/web/browser_selftest.py)
  set_tests_properties(web_browser_driver PROPERTIES LABELS web TIMEOUT 300)
endif()
add_test(NAME web_view_pages_in_chromium
         COMMAND ${PROJECT_SOURCE_DIR}/tests/web/view_test.py $<TARGET_FILE:wtsim> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/tests/artefacts)
# The live page's charts, fed a recorded run as a stream by a local server (the page as built
# into wtsim): they follow their data on both axes and nothing is drawn over it.
add_test(NAME web_live_page_in_chromium
         COMMAND ${PROJECT_SOURCE_DIR}/tests/web/live_page_test.py $<TARGET_FILE:wtsim>
                 ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/tests/artefacts)
# Each starts chromium, the longest of the tests beside clang-tidy: started early.
set_tests_properties(web_view_pages_in_chromium web_live_page_in_chromium
                     PROPERTIES LABELS web TIMEOUT 300 COST 30)
if(WTSIM_PLAIN_TREE)
  add_test(NAME vcan_setup_says_what_to_do
           COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/vcan_setup_test.sh)
endif()
add_test(NAME vm_run_reports_status_and_times_out
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/vm_run_test.sh ${CMAKE_BINARY_DIR}/src)
set_tests_properties(vm_run_reports_status_and_times_out PROPERTIES LABELS e2e COST 40
                     TIMEOUT 600)
# vm-run --forward: busybox httpd in the VM answers the host's curl on 127.0.0.1:PORT.
add_test(NAME vm_run_forwards_tcp_to_the_vm
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/vm_run_forward_test.sh ${CMAKE_BINARY_DIR}/src)
set_tests_properties(vm_run_forwards_tcp_to_the_vm PROPERTIES LABELS e2e COST 30
                     TIMEOUT 600)
add_test(NAME systemd_units_verify
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/systemd_verify_test.sh ${CMAKE_BINARY_DIR}/src)
# systemd notification for real: READY=1, WATCHDOG=1 while the loop counts and none once it
# stalls, STOPPING=1 (sd_notify datagrams on a NOTIFY_SOCKET of the test's own), through the
# controller's wiring in a probe whose loop the test stalls; the real controller failing at setup
# sends nothing.
add_executable(wtsim_sd_notify_probe support/sd_notify_probe.cpp)
target_link_libraries(wtsim_sd_notify_probe PRIVATE wtsim_rt_apps wtsim_sd_notify)
add_test(NAME sd_notify_ready_watchdog_stall
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/sd_notify_test.py
                 $<TARGET_FILE:wtsim_sd_notify_probe> $<TARGET_FILE:wtsim-controller>
                 ${PROJECT_SOURCE_DIR}/config/scenarios/table1.yaml)
set_tests_properties(sd_notify_ready_watchdog_stall PROPERTIES TIMEOUT 900)
# A whole CANopen session (canopen::Master and two canopen::DriveDevice from the shipped drive
# files, in memory, virtual time) written as a candump -L log, decoded by the independent reader
# tests/e2e/canopen_dbc.py with config/can/wtsim.dbc and config/can/wtsim-drive.eds: every frame
# explained, the SDO objects named by the EDS, the CiA 402 walk and the torque in order. The
# reader itself is tested on hand-written CiA 301 frames (canopen_dbc_reader).
if(WTSIM_PLAIN_TREE)
  add_test(NAME canopen_dbc_reader COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/canopen_dbc_test.py)
endif()
add_executable(wtsim_canopen_session_log support/canopen_session_log.cpp)
target_link_libraries(wtsim_canopen_session_log PRIVATE wtsim_config)
add_test(NAME canopen_session_log_decodes
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/canopen_session_log_test.py
                 $<TARGET_FILE:wtsim_canopen_session_log> ${PROJECT_SOURCE_DIR})
add_test(NAME install_and_debian_package
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/install_test.sh ${CMAKE_BINARY_DIR})
add_test(NAME install_writes_only_under_prefix
         COMMAND ${PROJECT_SOURCE_DIR}/tests/e2e/install_cwd_test.sh ${CMAKE_BINARY_DIR})
# install_writes_only_under_prefix alone: it holds every file of the checkout outside the build
# trees to be unchanged while it runs (the Python tests' __pycache__ would not be).
set_tests_properties(install_writes_only_under_prefix PROPERTIES RUN_SERIAL TRUE)
# The tests that run ninja in this tree (cpack's preinstall, the layering probes) take turns with
# each other and with clang-tidy, which reads ninja's dependency log; the other tests go on beside
# them.
set_tests_properties(install_and_debian_package PROPERTIES RESOURCE_LOCK build_tree COST 25)

# The build enforces the layers (src/CMakeLists.txt): an include against the direction does not
# compile. The same probe builds against the layer that may use the header.
add_library(wtsim_layering_wrong_way OBJECT EXCLUDE_FROM_ALL layering/wrong_way_include.cpp)
target_link_libraries(wtsim_layering_wrong_way PRIVATE wtsim_control)
add_library(wtsim_layering_right_way OBJECT EXCLUDE_FROM_ALL layering/wrong_way_include.cpp)
target_link_libraries(wtsim_layering_right_way PRIVATE wtsim_sim)
add_test(NAME layers_refuse_a_wrong_way_include
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target wtsim_layering_wrong_way)
set_tests_properties(layers_refuse_a_wrong_way_include PROPERTIES RESOURCE_LOCK build_tree
  PASS_REGULAR_EXPRESSION "wtsim/sim/offline_bench.hpp: No such file or directory")
add_test(NAME layers_allow_the_right_way
         COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target wtsim_layering_right_way)
set_tests_properties(layers_allow_the_right_way PROPERTIES RESOURCE_LOCK build_tree)
