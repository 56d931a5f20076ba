# The libFuzzer targets, a project of their own because they need clang
# (the main build uses g++). Built and run by tests/fuzz/run-fuzzers.sh:
#   cmake -S tests/fuzz/standalone -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++
# Every target is built with AddressSanitizer and UndefinedBehaviorSanitizer
# (no recovery: the first report stops the run).
cmake_minimum_required(VERSION 3.25)
project(rlg_fuzz LANGUAGES CXX)

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang with libFuzzer (Debian 12: clang and libclang-rt-14-dev); "
                      "configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

find_package(fmt 9 REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

set(root ${CMAKE_CURRENT_LIST_DIR}/../../..)
set(sanitize -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
include(${root}/cmake/EmbedText.cmake)

# Everything the targets reach is instrumented for coverage and sanitized.
file(GLOB firmware_sources CONFIGURE_DEPENDS ${root}/firmware/src/*.cpp)
add_library(fuzz_firmware STATIC ${firmware_sources})
target_include_directories(fuzz_firmware PUBLIC ${root}/firmware/include)
target_compile_options(fuzz_firmware PRIVATE -fno-exceptions -fno-rtti)

# The host readers (candump, records, calibration, Allan, the firmware's
# configuration), the capture replay (sidecar and raw captures) and the
# scenario reader with the built-in scenarios.
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp rlg::sim::builtin paper_json ${root}/sim/scenarios/paper.json)
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp rlg::sim::builtin paper_noisy_json
               ${root}/sim/scenarios/paper-noisy.json)
add_library(fuzz_canlog STATIC
  ${root}/host_tools/common/candump.cpp ${root}/host_tools/common/records.cpp ${root}/host_tools/common/output_file.cpp
  ${root}/host_tools/common/interrupt.cpp ${root}/host_tools/common/standard_streams.cpp
  ${root}/host_tools/common/calibration.cpp
  ${root}/host_tools/common/pipeline_setup.cpp ${root}/host_tools/common/allan.cpp ${root}/host_tools/common/nnls.cpp
  ${root}/host_tools/rlg-canlog/decoder.cpp
  ${root}/hal/replay/capture_format.cpp ${root}/hal/replay/adc_source.cpp ${root}/hal/replay/stream_adc_source.cpp
  ${root}/hal/replay/wav_capture.cpp ${root}/hal/replay/npy_capture.cpp ${root}/host_tools/common/progress.cpp
  ${root}/sim/src/scenario.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp)
target_include_directories(fuzz_canlog PUBLIC ${root}/host_tools/common ${root}/host_tools/rlg-canlog ${root}/hal/include
                           ${root}/hal/replay/include ${root}/sim/include)
target_link_libraries(fuzz_canlog PUBLIC fuzz_firmware fmt::fmt-header-only nlohmann_json::nlohmann_json Eigen3::Eigen)

foreach(lib fuzz_firmware fuzz_canlog)
  target_compile_options(${lib} PRIVATE ${sanitize} -fsanitize=fuzzer-no-link)
endforeach()

foreach(name command_parser candump_reader node_commands capture_sidecar scenario records_csv calibration_json raw_capture)
  add_executable(fuzz_${name} ${CMAKE_CURRENT_LIST_DIR}/../fuzz_${name}.cpp)
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_LIST_DIR}/..)
  target_link_libraries(fuzz_${name} PRIVATE fuzz_canlog)
  target_compile_options(fuzz_${name} PRIVATE ${sanitize} -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE ${sanitize} -fsanitize=fuzzer)
endforeach()
