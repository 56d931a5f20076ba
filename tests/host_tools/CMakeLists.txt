# The programs, as a user runs them.
set(out ${CMAKE_CURRENT_BINARY_DIR})

add_test(NAME rlg_run.simulate COMMAND rlg-run --simulate paper -d 4 -o ${out}/sim_records.csv -q)
set_tests_properties(rlg_run.simulate PROPERTIES
  PASS_REGULAR_EXPRESSION "rlg-run: 8000000 sample pairs in [0-9.]+ s \\([0-9.]+x real time\\); [0-9]+ crossings, 2 records; flags seen: none")

add_test(NAME rlg_sim.capture_for_replay COMMAND rlg-sim -d 3 -o ${out}/capture -q)
set_tests_properties(rlg_sim.capture_for_replay PROPERTIES FIXTURES_SETUP capture)

add_test(NAME rlg_run.replay_capture COMMAND rlg-run --capture ${out}/capture/capture.json -r 100 -o ${out}/replay.csv -q)
set_tests_properties(rlg_run.replay_capture PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "6000000 sample pairs .*[0-9]+ crossings, 29[0-9] records")

add_test(NAME rlg_run.raw_needs_the_dither_frequency COMMAND rlg-run --raw ${out}/capture/capture.bin --fs 2000000 --bits 14 -q)
set_tests_properties(rlg_run.raw_needs_the_dither_frequency PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "give --dither-frequency")

add_test(NAME rlg_run.raw_with_options COMMAND rlg-run --raw ${out}/capture/capture.bin --fs 2000000 --bits 14
         --dither-frequency 359 -o ${out}/raw.csv -q)
set_tests_properties(rlg_run.raw_with_options PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "6000000 sample pairs .* 1 records; flags seen: none")

add_test(NAME rlg_run.missing_capture COMMAND rlg-run --capture ${out}/nothing_here.json -q)
set_tests_properties(rlg_run.missing_capture PROPERTIES
  PASS_REGULAR_EXPRESSION "rlg-run: bad capture: .*nothing_here.json: cannot open the capture sidecar")

add_test(NAME rlg_run.bad_config COMMAND rlg-run --simulate paper -d 1 -r 7 -q)
set_tests_properties(rlg_run.bad_config PROPERTIES
  PASS_REGULAR_EXPRESSION "invalid firmware configuration: sample_rate_hz \\* 1000 / output_rate_mhz is not a whole number")
