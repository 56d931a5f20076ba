cmake_minimum_required(VERSION 3.25)
project(rlg_lockin
  VERSION 0.1.0
  DESCRIPTION "Lock-in error compensation for mechanically dithered ring laser gyros"
  LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(ProjectWarnings)
include(EmbedText)

# Cross build for a microcontroller (cmake --preset cortex-m4f): only the
# firmware and the bare-metal HAL bindings, no host libraries.
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(firmware)
  add_subdirectory(hal/adc_wire)
  foreach(binding cortex_m mps2_an386 stm32h7)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/hal/${binding}/CMakeLists.txt)
      add_subdirectory(hal/${binding})
    endif()
  endforeach()
  return()
endif()

option(RLG_BUILD_TESTS "Build the GoogleTest suites" ON)
option(RLG_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# Python with host_tools/python/requirements.txt installed (plots, the
# allantools cross-check); the README's commands create it as build/venv.
set(RLG_PYTHON "${CMAKE_SOURCE_DIR}/build/venv/bin/python" CACHE FILEPATH "Python with the pinned host packages")

# Host-side dependencies, all from Debian 12 packages (see README).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 2.1 REQUIRED)
find_package(fmt 9 REQUIRED)

add_subdirectory(firmware)
add_subdirectory(sim)
add_subdirectory(hal)
add_subdirectory(host_tools)

if(RLG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
  add_subdirectory(studies)  # measuring programs (they share the tests' firmware-on-simulator harness)
endif()
