cmake_minimum_required(VERSION 3.24)
project(wtsim VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(WTSIM_BUILD_TESTS "Build the test suite" ON)
option(WTSIM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
set(WTSIM_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address,undefined")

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

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(src)

if(WTSIM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(WTSIM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
