# Programs a person runs.
add_executable(rlg-sim rlg-sim/main.cpp)
target_link_libraries(rlg-sim PRIVATE rlg::sim CLI11::CLI11 fmt::fmt)
rlg_project_options(rlg-sim)
install(TARGETS rlg-sim RUNTIME DESTINATION bin)
