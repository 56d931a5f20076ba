# The physics simulator library (rlg::sim): scenarios, dither and input
# models, the beat-equation integrator, readout/ADC, capture and truth files.
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp rlg::sim::builtin paper_json
               ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/paper.json)
rlg_embed_text(${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp rlg::sim::builtin paper_noisy_json
               ${CMAKE_CURRENT_SOURCE_DIR}/scenarios/paper-noisy.json)

add_library(rlg_sim STATIC
  src/rng.cpp
  src/scenario.cpp
  src/physics.cpp
  src/simulator.cpp
  src/kernels.cpp
  src/capture.cpp
  src/validation.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/builtin_paper_noisy.cpp)
add_library(rlg::sim ALIAS rlg_sim)
target_include_directories(rlg_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rlg_sim PUBLIC nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
rlg_project_options(rlg_sim)
# The grid kernels need -O3 (GCC 12 vectorises only there) and
# -fno-trapping-math (lets it if-convert the envelope selects). Neither
# changes a single rounding: results are bit-identical to the scalar code.
set_source_files_properties(src/kernels.cpp PROPERTIES COMPILE_OPTIONS "-O3;-fno-trapping-math")
