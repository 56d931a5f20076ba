# The firmware: portable C++20, no heap, no exceptions, no RTTI. One source
# pair per stage of Fig. 1 (README, "The firmware"); the same sources build
# for the host and for the Cortex-M images.
add_library(rlg_firmware STATIC
  src/fixed.cpp
  src/pipeline_config.cpp
  src/updown_counter.cpp
  src/signal_monitor.cpp
  src/crossing_detect.cpp
  src/frontend_filter.cpp
  src/crossing_error.cpp
  src/sync_lowpass.cpp
  src/output_record.cpp
  src/calibration_estimator.cpp
  src/orientation_check.cpp
  src/dynamic_lockin.cpp
  src/pipeline.cpp
  src/can_protocol.cpp
  src/can_node.cpp)
add_library(rlg::firmware ALIAS rlg_firmware)
target_include_directories(rlg_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(rlg_firmware PRIVATE -fno-exceptions -fno-rtti)
rlg_project_options(rlg_firmware)
