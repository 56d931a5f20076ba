# Simulator tests. Each asserts a measured physical or numerical quantity.
function(rlg_sim_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE rlg::sim GTest::gtest_main fmt::fmt)
  target_compile_definitions(${name} PRIVATE RLG_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  rlg_project_options(${name})
  # Index-to-double conversions are everywhere in test arithmetic.
  target_compile_options(${name} PRIVATE -Wno-conversion -Wno-double-promotion)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900 ${ARGN})
endfunction()

rlg_sim_test(test_fastmath_rng)
rlg_sim_test(test_scenario)
rlg_sim_test(test_dither)
rlg_sim_test(test_beat_physics)

rlg_sim_test(test_long_runs LABELS slow)

# The program itself: a short run succeeds and reports; a bad scenario is
# refused with exit code 2 and the field named.
add_test(NAME rlg_sim.short_run COMMAND rlg-sim --duration 3 --out ${CMAKE_CURRENT_BINARY_DIR}/rlg_sim_short -q)
set_tests_properties(rlg_sim.short_run PROPERTIES
  PASS_REGULAR_EXPRESSION "stationary phase \\(eq\\. 3\\) vs integration, [0-9]+ crossings: correlation (1\\.000000|0\\.999[0-9]+)")
add_test(NAME rlg_sim.bad_field COMMAND rlg-sim --set adc.bitz=12 --no-capture -q)
set_tests_properties(rlg_sim.bad_field PROPERTIES WILL_FAIL TRUE)
add_test(NAME rlg_sim.bad_field_message COMMAND rlg-sim --set adc.bitz=12 --no-capture -q)
set_tests_properties(rlg_sim.bad_field_message PROPERTIES
  PASS_REGULAR_EXPRESSION "adc\\.bitz: unknown field \\(allowed here: bits, full_scale_v, sample_rate_hz\\)")

# Bit-exactness: the vectorised library (with its AVX2 / AVX-512 clones) and
# the scalar build of the same code give identical bytes and truth.
add_executable(sim_digest sim_digest.cpp)
target_link_libraries(sim_digest PRIVATE rlg::sim)
add_executable(sim_digest_scalar sim_digest.cpp)
target_link_libraries(sim_digest_scalar PRIVATE rlg_sim_scalar)
foreach(t sim_digest sim_digest_scalar)
  rlg_project_options(${t})
endforeach()
add_test(NAME sim.vector_and_scalar_builds_are_bit_identical
  COMMAND ${CMAKE_COMMAND} -DA=$<TARGET_FILE:sim_digest> -DB=$<TARGET_FILE:sim_digest_scalar>
          -P ${CMAKE_CURRENT_SOURCE_DIR}/compare_outputs.cmake)
