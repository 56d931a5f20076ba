# Studies: measuring programs and their results, not tests (none is in ctest).
# Each folder holds a program, the scripts that read its output and the
# results they made; its README says how to run it.

# turnaround/: the measuring instrument of issue 11 (turnaround estimates and
# G's error against the simulator's truth) and the study that chose the
# firmware's harmonic turnaround model (DESIGN.md, results.md).
add_executable(fw_turnaround_study turnaround/turnaround_study.cpp)
target_include_directories(fw_turnaround_study PRIVATE ${PROJECT_SOURCE_DIR}/tests/firmware)
target_link_libraries(fw_turnaround_study PRIVATE rlg::firmware rlg_hal rlg::sim rlg_hal_sim)
rlg_project_options(fw_turnaround_study)
target_compile_options(fw_turnaround_study PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast
                                                   -Wno-sign-conversion)
