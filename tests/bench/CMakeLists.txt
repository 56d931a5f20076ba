find_package(benchmark REQUIRED)
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE rlg::sim benchmark::benchmark)
rlg_project_options(bench_sim)
