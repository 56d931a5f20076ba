add_subdirectory(sim)
if(RLG_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
