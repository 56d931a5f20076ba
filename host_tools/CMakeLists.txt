# Programs a person runs.
add_executable(rlg-sim rlg-sim/main.cpp)
target_link_libraries(rlg-sim PRIVATE rlg::sim CLI11::CLI11 fmt::fmt)
rlg_project_options(rlg-sim)
install(TARGETS rlg-sim RUNTIME DESTINATION bin)

add_executable(rlg-run rlg-run/main.cpp)
target_link_libraries(rlg-run PRIVATE rlg::firmware rlg_hal_replay rlg_hal_sim CLI11::CLI11 fmt::fmt)
rlg_project_options(rlg-run)
install(TARGETS rlg-run RUNTIME DESTINATION bin)
