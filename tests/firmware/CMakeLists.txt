# Firmware tests: one file per Fig. 1 stage, plus the pipeline against the
# simulator's truth.
function(rlg_fw_test name)
  cmake_parse_arguments(T "" "LABELS" "" ${ARGN})
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE rlg::firmware rlg_hal GTest::gtest_main ${T_UNPARSED_ARGUMENTS})
  rlg_project_options(${name})
  target_compile_options(${name} PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast)
  if(T_LABELS)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1800 LABELS ${T_LABELS})
  else()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  endif()
endfunction()

rlg_fw_test(test_fixed)
rlg_fw_test(test_config)
rlg_fw_test(test_updown_counter)
rlg_fw_test(test_signal_monitor)
rlg_fw_test(test_crossing_detect)
rlg_fw_test(test_frontend_filter)
rlg_fw_test(test_crossing_error)
rlg_fw_test(test_sync_lowpass)
rlg_fw_test(test_pipeline_vs_truth rlg::sim rlg_hal_sim)
rlg_fw_test(test_faults rlg::sim rlg_hal_sim)
rlg_fw_test(test_pipeline_properties rlg::sim rlg_hal_sim rlg_hal_replay)
rlg_fw_test(test_can_protocol)
rlg_fw_test(test_can_node rlg::sim rlg_hal_sim)
rlg_fw_test(test_plausibility rlg::sim rlg_hal_sim rlg_hal_replay)
rlg_fw_test(test_orientation_check)
rlg_fw_test(test_block_invariance rlg::sim rlg_hal_sim)
rlg_fw_test(test_recovery rlg::sim rlg_hal_sim)
rlg_fw_test(test_dynamic_lockin rlg::sim rlg_hal_sim)
rlg_fw_test(test_calibration_health rlg::sim rlg_hal_sim)
rlg_fw_test(test_integrity_hour rlg::sim rlg_hal_sim LABELS slow)

# The measuring instrument of issue 11 (turnaround estimates and G's error
# against the truth): a program, not part of ctest. See tests/firmware/study/.
add_executable(fw_turnaround_study turnaround_study.cpp)
target_link_libraries(fw_turnaround_study PRIVATE rlg::firmware rlg_hal rlg::sim rlg_hal_sim)
rlg_project_options(fw_turnaround_study)
target_compile_options(fw_turnaround_study PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast -Wno-sign-conversion)

# The proposed harmonic turnaround estimator (tests/firmware/study/m4) on the
# instrument's dumped windows, for the study's comparison with its numpy
# emulation. A program, not part of ctest.
add_executable(fw_harmonic_replay study/m4/harmonic_replay.cpp study/m4/harmonic_crossing.cpp)
target_include_directories(fw_harmonic_replay PRIVATE study/m4)
target_link_libraries(fw_harmonic_replay PRIVATE rlg::firmware)
rlg_project_options(fw_harmonic_replay)
target_compile_options(fw_harmonic_replay PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast -Wno-sign-conversion)
