# The libraries follow the layers; each links only the layers it may use, and each sees only the
# headers of those (wtsim_layer below), so an include against the direction fails to compile:
#
#   io   dsp -> model -> control, emulator ----------> bench -> sim -> config -> campaign -> apps
#                model -> can (frames, transports) -> canopen -> bench
#                model -> discon (a DISCON library) -> sim, apps
#                         can -> socketcan (Linux)   canopen -> config (drive files)   rt
#                                                            sim -> web (the operator page) -> apps
#
# (io, the atomic file writer, stands apart: sim (the identification's outputs), campaign and
# apps use it. ident, the plant identification, is on dsp only: control's self-tuning runs its
# recursive estimator and control reads the telemetry CSV as its samples; config reads a run's
# logs into them (the telemetry CSV, a candump bus log by the drive files); sim writes its
# estimate (JSON, the bench fragment); the apps only call them.)

# A layer's public headers are include/wtsim/<area>/; a target sees them through a directory of
# its own in the build tree that holds only that area (a symbolic link), and the areas of the
# targets it links, passed on by CMake.
function(wtsim_layer target area)
  set(dir ${PROJECT_BINARY_DIR}/layers/${area})
  file(MAKE_DIRECTORY ${dir}/wtsim)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/include/wtsim/${area} ${dir}/wtsim/${area} SYMBOLIC)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE ${dir})
  else()
    target_include_directories(${target} PUBLIC ${dir})
  endif()
endfunction()

add_library(wtsim_io STATIC io/atomic_file.cpp)
wtsim_layer(wtsim_io io)

add_library(wtsim_dsp STATIC dsp/transfer_function.cpp dsp/iir_filter.cpp)
wtsim_layer(wtsim_dsp dsp)
target_link_libraries(wtsim_dsp PUBLIC Eigen3::Eigen)

# The plant's identification from a run's telemetry: least squares, Eigen through dsp; no file.
add_library(wtsim_ident STATIC ident/identify.cpp ident/recursive.cpp)
wtsim_layer(wtsim_ident ident)
target_link_libraries(wtsim_ident PUBLIC wtsim_dsp)

add_library(wtsim_model STATIC
  model/design.cpp model/plant.cpp model/aero.cpp model/turbine.cpp model/wind.cpp
  model/reference_turbine.cpp model/pitch_actuator.cpp model/baseline_controller.cpp
  model/turbine_control.cpp)
wtsim_layer(wtsim_model model)
target_link_libraries(wtsim_model PUBLIC wtsim_dsp)

# A Bladed-style (DISCON) turbine controller in a shared library, loaded with dlopen: the model's
# TurbineController on the library's avrSWAP exchange.
add_library(wtsim_discon STATIC discon/discon.cpp)
wtsim_layer(wtsim_discon discon)
target_link_libraries(wtsim_discon PUBLIC wtsim_model PRIVATE ${CMAKE_DL_LIBS})

add_library(wtsim_control STATIC
  control/strategy.cpp control/analysis.cpp control/protection.cpp control/controller_core.cpp
  control/telemetry.cpp control/telemetry_samples.cpp control/excitation.cpp
  control/self_tuning.cpp control/deviation_table.cpp)
wtsim_layer(wtsim_control control)
# ident: the self-tuning's recursive estimator.
target_link_libraries(wtsim_control PUBLIC wtsim_model wtsim_ident)

add_library(wtsim_emulator STATIC emulator/emulator_core.cpp)
wtsim_layer(wtsim_emulator emulator)
target_link_libraries(wtsim_emulator PUBLIC wtsim_model)

# CAN frames and their transports: the in-process bus and the fault injector (header-only;
# model for the injector's seeded draws). SocketCAN is below.
add_library(wtsim_can INTERFACE)
wtsim_layer(wtsim_can can)
target_link_libraries(wtsim_can INTERFACE wtsim_model)

# CANopen (CiA 301) and the CiA 402 drive profile: pure codecs, the object dictionary, SDO
# server and client, PDOs, the EDS writer and reader and the state machines (no clock, socket or thread). It
# uses the can layer for can::Frame only.
add_library(wtsim_canopen STATIC
  canopen/object_dictionary.cpp
  canopen/sdo.cpp
  canopen/pdo.cpp
  canopen/eds.cpp
  canopen/eds_reader.cpp
  canopen/nmt.cpp
  canopen/heartbeat.cpp
  canopen/emcy.cpp
  canopen/drive402.cpp
  canopen/drive_device.cpp
  canopen/master.cpp
  canopen/master_config.cpp
  canopen/master_describe.cpp
  canopen/master_startup.cpp
  canopen/master_supervision.cpp
  canopen/master_cycle.cpp
  canopen/master_speed.cpp
  canopen/speed_loop.cpp
  canopen/probe.cpp
  canopen/candump.cpp
  canopen/receive_ids.cpp
)
wtsim_layer(wtsim_canopen canopen)
target_link_libraries(wtsim_canopen PUBLIC wtsim_can)

# The bench on the bus: the controller core behind the CANopen master, the emulator core behind
# the emulated CiA 402 drives, the same offline and in real time.
add_library(wtsim_bench STATIC bench/bus_config.cpp bench/controller_node.cpp
            bench/emulator_node.cpp)
wtsim_layer(wtsim_bench bench)
target_link_libraries(wtsim_bench PUBLIC wtsim_canopen wtsim_control wtsim_emulator)

# SocketCAN: Linux only, and only the real-time programs (and their tests) link it.
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_library(wtsim_socketcan STATIC can/socketcan.cpp)
  target_link_libraries(wtsim_socketcan PUBLIC wtsim_can)
endif()

add_library(wtsim_rt STATIC rt/realtime.cpp)
wtsim_layer(wtsim_rt rt)
target_link_libraries(wtsim_rt PUBLIC Threads::Threads)

add_library(wtsim_sim STATIC sim/metrics.cpp sim/offline_bench.cpp sim/identification.cpp)
wtsim_layer(wtsim_sim sim)
# io: the identification's outputs, written atomically.
# discon: the turbine's DISCON controllers, one per turbine that runs.
target_link_libraries(wtsim_sim PUBLIC wtsim_bench nlohmann_json::nlohmann_json
                      PRIVATE wtsim_io wtsim_discon)

add_library(wtsim_config STATIC
  config/yaml_reader.cpp
  config/scenario.cpp
  config/drive_file.cpp
  config/drive_draft.cpp
  config/run_log.cpp
)
wtsim_layer(wtsim_config config)
# canopen: the drive files are read into the CANopen master's node plans.
target_link_libraries(wtsim_config PUBLIC wtsim_sim wtsim_canopen yaml-cpp)

add_library(wtsim_campaign STATIC
  campaign/campaign.cpp campaign/record.cpp campaign/run_pool.cpp campaign/report.cpp
  campaign/realtime.cpp
  campaign/plot.cpp)
wtsim_layer(wtsim_campaign campaign)
target_link_libraries(wtsim_campaign PUBLIC wtsim_config PRIVATE wtsim_io Threads::Threads
                      nlohmann_json::nlohmann_json)

# The operator page (with the real-time programs): the live feed beside the loop, the HTTP server
# and the page, embedded from web/page.html into the build tree at configure time.
if(WTSIM_BUILD_REALTIME)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS web/page.html)
  file(READ web/page.html wtsim_page)
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/generated/page.cpp
       "// Generated from src/web/page.html at configure time.\n"
       "#include \"wtsim/web/server.hpp\"\n"
       "std::string_view wtsim::web::page_html() {\n"
       "  static constexpr char page[] = R\"wtsimpage(${wtsim_page})wtsimpage\";\n"
       "  return {page, sizeof page - 1};\n}\n")
  add_library(wtsim_web STATIC web/live.cpp web/recorded.cpp web/server.cpp
              ${CMAKE_CURRENT_BINARY_DIR}/generated/page.cpp)
  wtsim_layer(wtsim_web web)
  target_compile_definitions(wtsim_web PRIVATE WTSIM_DYGRAPHS_DIR="${WTSIM_DYGRAPHS_DIR}")
  target_link_libraries(wtsim_web PUBLIC wtsim_sim nlohmann_json::nlohmann_json
                        PRIVATE PkgConfig::HTTPLIB Threads::Threads)
endif()

add_executable(wtsim
  apps/wtsim_main.cpp
  apps/analyze_command.cpp
  apps/simulate_command.cpp
  apps/campaign_command.cpp
  apps/drive_command.cpp
  apps/identify_command.cpp
)
target_compile_definitions(wtsim PRIVATE
  WTSIM_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/plot_campaign.py")
target_link_libraries(wtsim PRIVATE wtsim_campaign wtsim_io CLI11::CLI11
                      nlohmann_json::nlohmann_json)
if(WTSIM_BUILD_REALTIME)  # wtsim view: the operator page for recorded runs and campaigns
  target_sources(wtsim PRIVATE apps/view_command.cpp)
  target_compile_definitions(wtsim PRIVATE WTSIM_WITH_VIEW)
  target_link_libraries(wtsim PRIVATE wtsim_web)
  # wtsim drive probe: a drive asked over SDO on SocketCAN
  target_compile_definitions(wtsim PRIVATE WTSIM_WITH_PROBE)
  target_link_libraries(wtsim PRIVATE wtsim_socketcan wtsim_rt)
endif()
install(TARGETS wtsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

if(NOT WTSIM_BUILD_REALTIME)
  return()
endif()

# ---- the real-time pair ----
add_library(wtsim_rt_apps STATIC apps/rt_support.cpp)
target_link_libraries(wtsim_rt_apps PUBLIC wtsim_canopen wtsim_control wtsim_rt spdlog::spdlog CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_include_directories(wtsim_rt_apps PUBLIC apps)

# systemd notification (READY=1, WATCHDOG=1, STOPPING=1) for wtsim-controller: libsystemd's
# sd_notify, from Debian's libsystemd-dev.
add_library(wtsim_sd_notify STATIC apps/sd_supervisor.cpp)
target_link_libraries(wtsim_sd_notify PUBLIC wtsim_rt spdlog::spdlog PkgConfig::LIBSYSTEMD)
target_include_directories(wtsim_sd_notify PUBLIC apps)

add_executable(wtsim-controller apps/controller_main.cpp)
target_link_libraries(wtsim-controller PRIVATE wtsim_rt_apps wtsim_sd_notify wtsim_socketcan wtsim_discon
                      wtsim_config wtsim_io wtsim_web)
add_executable(wtsim-emulator apps/emulator_main.cpp)
target_link_libraries(wtsim-emulator PRIVATE wtsim_rt_apps wtsim_socketcan wtsim_config wtsim_io)
install(TARGETS wtsim-controller wtsim-emulator RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
