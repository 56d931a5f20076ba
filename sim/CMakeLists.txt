# The physics simulator library (rlg::sim): scenarios, dither and input
# models, the beat-equation integrator, readout/ADC, capture and truth files.
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp rlg::sim::builtin paper_json
               ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/paper.json)
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp rlg::sim::builtin paper_noisy_json
               ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/paper-noisy.json)

set(RLG_SIM_SOURCES
  src/rng.cpp
  src/scenario.cpp
  src/physics.cpp
  src/simulator.cpp
  src/kernels.cpp
  src/capture.cpp
  src/validation.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp)

# The JSON field reader (header only, include/rlg/sim/json_fields.hpp): also
# for capture sidecars (hal/replay), calibration files and rlg-gyrod's
# configuration, none of which needs the simulator.
add_library(rlg_json_fields INTERFACE)
target_include_directories(rlg_json_fields INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rlg_json_fields INTERFACE nlohmann_json::nlohmann_json fmt::fmt)

find_package(Threads REQUIRED)  # SimulatorOptions::pipelined
function(rlg_sim_library name)
  add_library(${name} STATIC ${RLG_SIM_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  # The capture writer's files go through host_tools' OutputFile (whole or not at all).
  target_link_libraries(${name} PUBLIC nlohmann_json::nlohmann_json Threads::Threads PRIVATE fmt::fmt rlg_output_file)
  rlg_project_options(${name})
endfunction()

# The library the programs use. Its grid kernels need -O3 (GCC 12 vectorises
# only there) and -fno-trapping-math (lets it if-convert the envelope
# selects); neither changes a single rounding.
rlg_sim_library(rlg_sim)
add_library(rlg::sim ALIAS rlg_sim)
set_source_files_properties(src/kernels.cpp TARGET_DIRECTORY rlg_sim PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")

# The same code with no vector clones and no vectorisation: the tests prove
# that it produces the same bytes (tests/sim/CMakeLists.txt).
if(RLG_BUILD_TESTS)
  rlg_sim_library(rlg_sim_scalar)
  target_compile_definitions(rlg_sim_scalar PRIVATE RLG_SIM_NO_CLONES)
  target_compile_options(rlg_sim_scalar PRIVATE -fno-tree-vectorize)
endif()
