cmake_minimum_required(VERSION 3.24)
project(wtsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(WTSIM_BUILD_TESTS "Build the test suite" ON)
option(WTSIM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# The real-time pair (wtsim-controller, wtsim-emulator: spdlog, libsystemd); the offline wtsim
# needs neither (the main job's `main` preset leaves them out).
option(WTSIM_BUILD_REALTIME "Build the real-time programs" ON)
if(WTSIM_BUILD_TESTS AND NOT WTSIM_BUILD_REALTIME)
  message(FATAL_ERROR "WTSIM_BUILD_TESTS needs WTSIM_BUILD_REALTIME (the suite tests the pair)")
endif()
option(WTSIM_FUZZ "Build the libFuzzer targets (clang)" OFF)
set(WTSIM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")

# ccache, when it is installed (tools/install-deps test installs it): a second build tree of the
# same sources, a fresh clone beside this one among them, compiles only what differs. Paths are
# hashed relative to the checkout's parent (CCACHE_BASEDIR) and without the build directory
# (CCACHE_NOHASHDIR: the debug information then names the first tree's directory).
find_program(WTSIM_CCACHE ccache)
if(WTSIM_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  cmake_path(GET PROJECT_SOURCE_DIR PARENT_PATH wtsim_checkout_parent)
  set(CMAKE_CXX_COMPILER_LAUNCHER env CCACHE_BASEDIR=${wtsim_checkout_parent} CCACHE_NOHASHDIR=1
                                  ${WTSIM_CCACHE})
endif()

# Warnings are errors everywhere (CMAKE_COMPILE_WARNING_AS_ERROR is set by the presets
# too; set here so a plain configure gets the same).
set(CMAKE_COMPILE_WARNING_AS_ERROR ON)
add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual
                    -Wimplicit-fallthrough -Wcast-qual -Wformat=2)

if(WTSIM_SANITIZE)
  add_compile_options(-fsanitize=${WTSIM_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${WTSIM_SANITIZE})
endif()
if(WTSIM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
if(WTSIM_BUILD_REALTIME)
  find_package(spdlog REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(LIBSYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
  # The operator page (wtsim-controller --http, wtsim view): Debian's cpp-httplib, and dygraphs
  # from libjs-dygraphs at its installed path, read when a server starts.
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  set(WTSIM_DYGRAPHS_DIR /usr/share/javascript/dygraphs CACHE PATH
      "where libjs-dygraphs installs dygraph.min.js and dygraph.min.css")
  if(NOT EXISTS ${WTSIM_DYGRAPHS_DIR}/dygraph.min.js)
    message(WARNING "${WTSIM_DYGRAPHS_DIR}/dygraph.min.js not found: the operator page needs "
                    "libjs-dygraphs at run time")
  endif()
endif()
include(GNUInstallDirs)

add_subdirectory(src)

if(WTSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WTSIM_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(WTSIM_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

# ---- installation: programs, config/ as /etc/wtsim defaults, units, vcan-setup ----
# config/ and the units are laid out at install time (cmake/install_layout.cmake) so that the same
# tree installs under any --prefix and into the Debian package.
install(CODE "set(WTSIM_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")")
install(CODE "set(WTSIM_BINARY_DIR \"${PROJECT_BINARY_DIR}\")")
install(SCRIPT cmake/install_layout.cmake)
install(FILES systemd/sysusers.d/wtsim.conf DESTINATION lib/sysusers.d)
install(PROGRAMS vcan-setup/setup vcan-setup/teardown vcan-setup/vm-run
        DESTINATION ${CMAKE_INSTALL_DATADIR}/wtsim/vcan-setup)
install(FILES vcan-setup/README.md vcan-setup/networkd/80-can0.network.example
        DESTINATION ${CMAKE_INSTALL_DATADIR}/wtsim/vcan-setup)
install(FILES vcan-setup/networkd/80-vcan0.netdev vcan-setup/networkd/80-vcan0.network
        DESTINATION lib/systemd/network)
install(FILES vcan-setup/modules-load.d/wtsim-can.conf DESTINATION lib/modules-load.d)
install(PROGRAMS tools/plot_campaign.py DESTINATION ${CMAKE_INSTALL_DATADIR}/wtsim)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})

# ---- a Debian package from the same rules: cpack -G DEB (in the build directory) ----
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME wtsim)
set(CPACK_PACKAGE_CONTACT "wtsim developers <dev@wtsim.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
    "Wind-turbine emulation on a motor test bench: inertia compensation over SocketCAN")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "python3-matplotlib, iproute2")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "can-utils, rt-tests")
# /etc/wtsim files are conffiles (local edits survive upgrades); postinst creates the user.
file(GLOB_RECURSE wtsim_config_files RELATIVE ${PROJECT_SOURCE_DIR}/config ${PROJECT_SOURCE_DIR}/config/*)
list(SORT wtsim_config_files)
list(TRANSFORM wtsim_config_files PREPEND "/etc/wtsim/")
list(JOIN wtsim_config_files "\n" wtsim_conffiles)
file(WRITE ${PROJECT_BINARY_DIR}/debian/conffiles "${wtsim_conffiles}\n")
file(WRITE ${PROJECT_BINARY_DIR}/debian/postinst
     "#!/bin/sh\nset -e\nif [ \"$1\" = configure ]; then\n"
     "  systemd-sysusers wtsim.conf >/dev/null 2>&1 || true\n"
     "  systemctl daemon-reload >/dev/null 2>&1 || true\nfi\n")
file(CHMOD ${PROJECT_BINARY_DIR}/debian/postinst PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE
     GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    "${PROJECT_BINARY_DIR}/debian/conffiles;${PROJECT_BINARY_DIR}/debian/postinst")
include(CPack)
