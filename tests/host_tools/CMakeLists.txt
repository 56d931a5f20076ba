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

# 2 MHz data given as 1 MHz: the dither measures at half its frequency (its
# period at twice the nominal one). Refused with both frequencies and what
# to give instead, exit code 2, and no output touched: the existing records
# file keeps its bytes, the crossings file never appears.
add_test(NAME rlg_run.raw_wrong_sample_rate_is_refused COMMAND sh -c
         "printf keep > ${out}/wrong_fs.csv; rm -f ${out}/wrong_fs_crossings.csv; $<TARGET_FILE:rlg-run> --raw ${out}/capture/capture.bin --fs 1000000 --bits 14 --dither-frequency 359 -o ${out}/wrong_fs.csv --crossings ${out}/wrong_fs_crossings.csv -q; echo exit=$?; cat ${out}/wrong_fs.csv; echo; test -e ${out}/wrong_fs_crossings.csv && echo crossings-written; true")
set_tests_properties(rlg_run.raw_wrong_sample_rate_is_refused PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "rlg-run: the dither measures 179\\.[0-9]+ Hz in this capture, more than 5 % from the nominal 359\\.00 Hz: --fs or --dither-frequency is wrong\\. If the dither is 359\\.00 Hz the capture was sampled at about 2000000 Hz \\(--fs 2000000\\); if it was sampled at 1000000 Hz the dither is about 179\\.[0-9]+ Hz \\(--dither-frequency 179\\.[0-9]+\\)\\. Nothing written\\.[\r\n]+exit=2[\r\n]+keep[\r\n]+$"
  FAIL_REGULAR_EXPRESSION "crossings-written")

add_test(NAME rlg_run.missing_capture COMMAND rlg-run --capture ${out}/nothing_here.json -q)
set_tests_properties(rlg_run.missing_capture PROPERTIES
  PASS_REGULAR_EXPRESSION "rlg-run: bad capture: .*nothing_here.json: cannot open the capture sidecar")

add_test(NAME rlg_run.bad_config COMMAND rlg-run --simulate paper -d 1 -r 7 -q)
set_tests_properties(rlg_run.bad_config PROPERTIES
  PASS_REGULAR_EXPRESSION "invalid firmware configuration \\(--output-rate\\): output rate: 7 records/s gives an output period of 285714 samples at 2000000 Hz; it must be a whole number of samples")

# Streams: rlg-sim's samples on stdout (--out - --meta DIR) through a pipe into rlg-run, no capture on disk: the
# records equal the replay of the same capture from its file. A cut stream gives a prefix of them and says where
# it ended. The reader of rlg-sim's stdout going away is a message and exit code 1, not a death by SIGPIPE (141),
# and the sidecar of the pairs written stays. (No ';' in these expressions: CMake would split one into two, either
# of which passes.)
set(streams sh ${CMAKE_CURRENT_SOURCE_DIR}/test_streams.sh)
set(bin $<TARGET_FILE_DIR:rlg-run>)
add_test(NAME rlg_run.stream_from_rlg_sim_equals_the_file COMMAND ${streams} pipe ${bin} ${out})
set_tests_properties(rlg_run.stream_from_rlg_sim_equals_the_file PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "identical: 29[0-9] record lines")
add_test(NAME rlg_run.stream_cut_mid_block COMMAND ${streams} cut ${bin} ${out})
set_tests_properties(rlg_run.stream_cut_mid_block PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "stdin: the stream ended after 5000518 sample pairs \\(2.500259 s\\) and 3 more bytes: a partial sample pair, not decoded; the records \\(24[0-9]\\) end at sample 24[0-9]0000 .*give no record.*prefix of the full run: 24[0-9] record lines")
add_test(NAME rlg_run.stream_from_a_fifo COMMAND ${streams} fifo ${bin} ${out})
set_tests_properties(rlg_run.stream_from_a_fifo PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "adc.fifo: the stream ended after 6000000 sample pairs")
add_test(NAME rlg_run.stream_from_a_character_device COMMAND rlg-run --raw /dev/null --fs 2000000 --bits 14
         --dither-frequency 359 -q -o ${out}/null.csv)
set_tests_properties(rlg_run.stream_from_a_character_device PROPERTIES
  PASS_REGULAR_EXPRESSION "/dev/null: the stream ended after 0 sample pairs")
add_test(NAME rlg_run.stream_code_out_of_range COMMAND ${streams} bad_code ${bin} ${out})
set_tests_properties(rlg_run.stream_code_out_of_range PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "bad capture: stdin: sample pair 0 holds code -?[0-9]+ outside the 12-bit range.*exit 2")
add_test(NAME rlg_sim.stdout_is_the_capture COMMAND ${streams} bytes ${bin} ${out})
set_tests_properties(rlg_sim.stdout_is_the_capture PROPERTIES FIXTURES_REQUIRED capture
  PASS_REGULAR_EXPRESSION "stdout holds capture.bin's 24000000 bytes")
add_test(NAME rlg_sim.stdout_reader_goes_away COMMAND ${streams} epipe ${bin} ${out})
set_tests_properties(rlg_sim.stdout_reader_goes_away PROPERTIES
  PASS_REGULAR_EXPRESSION "rlg-sim: stdout: the reader closed the stream \\(broken pipe\\) after [0-9]+ sample pairs. kept epipe_meta/capture.json .*rlg-sim exit 1: the sidecar holds the [0-9]+ pairs written")
add_test(NAME rlg_sim.stdout_needs_meta COMMAND rlg-sim -d 1 --out -)
set_tests_properties(rlg_sim.stdout_needs_meta PROPERTIES PASS_REGULAR_EXPRESSION "--out - needs --meta DIR")
# rlg-paper on two threads (the simulator's integration in one; its readout and the firmware in the other): the same records as on one.
add_test(NAME rlg_paper.two_threads_same_records COMMAND ${streams} paper_threads ${bin} ${out})
set_tests_properties(rlg_paper.two_threads_same_records PROPERTIES PASS_REGULAR_EXPRESSION "identical: 6[0-9] lines")

# Progress where nobody watches: stderr to a file gives plain lines at the interval; on a terminal
# (script(1) gives one) the carriage-return line stays.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
set(check_progress "${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_progress.py")
add_test(NAME progress.rlg_sim_log_lines COMMAND sh -c
  "RLG_PROGRESS_INTERVAL_S=0.4 $<TARGET_FILE:rlg-sim> -d 30 -o ${out}/progress_sim > /dev/null 2> ${out}/progress_sim.log && ${check_progress} rlg-sim ${out}/progress_sim.log log 0.4 3")
add_test(NAME progress.rlg_run_log_lines COMMAND sh -c
  "RLG_PROGRESS_INTERVAL_S=0.4 $<TARGET_FILE:rlg-run> --simulate paper -d 30 -o ${out}/progress_run.csv > /dev/null 2> ${out}/progress_run.log && ${check_progress} rlg-run ${out}/progress_run.log log 0.4 3")
add_test(NAME progress.rlg_paper_log_lines COMMAND sh -c
  "RLG_PROGRESS_INTERVAL_S=0.4 $<TARGET_FILE:rlg-paper> -d 70 --python '' -o ${out}/progress_paper > /dev/null 2> ${out}/progress_paper.log && ${check_progress} rlg-paper ${out}/progress_paper.log log 0.4 3")
add_test(NAME progress.rlg_sim_terminal COMMAND sh -c
  "script -qec '$<TARGET_FILE:rlg-sim> -d 40 --no-capture' /dev/null > ${out}/progress_tty.out && ${check_progress} rlg-sim ${out}/progress_tty.out tty 0.5 2")
set_tests_properties(progress.rlg_sim_log_lines progress.rlg_run_log_lines progress.rlg_paper_log_lines
  progress.rlg_sim_terminal PROPERTIES PASS_REGULAR_EXPRESSION "progress ok")

# Issue 12's probes (no silent loss): every output checked and whole, every
# refusal leaving an existing output as it was, numbers range-checked before
# narrowing, readers that refuse what is cut short or out of order, and
# SIGINT / SIGTERM sent to each long-running program; issue 22's: the same
# whatever the descriptors, pipes, paths and signals. Standard-library Python
# (rlg-sweep's probes with RLG_PYTHON).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  set(_probes ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/probes.py $<TARGET_FILE_DIR:rlg-run> ${out}/probes
      ${out}/capture)
  add_test(NAME robust.fixture COMMAND ${_probes} fixture)
  set_tests_properties(robust.fixture PROPERTIES FIXTURES_REQUIRED capture FIXTURES_SETUP robust
                       PASS_REGULAR_EXPRESSION "fixture: ok")
  foreach(probe run_out_dev_full run_candump_dev_full calib_missing_folder calib_dev_full allan_dev_full
                allan_missing_folder canlog_dev_full sim_refusal_keeps_the_capture sim_free_space_is_checked_first
                run_refusals_keep_the_output run_late_bad_code_leaves_no_records paper_plots_failure_is_an_error
                paper_refusal_keeps_the_folder run_options_never_wrap other_options_are_checked
                sidecar_sample_pairs_beyond_the_size_check
                sidecar_bits_and_types capture_is_a_folder calibration_q40_never_wraps calibration_fields_must_agree
                calib_refuses_a_non_finite_result records_cut_in_the_last_field records_sequence_must_be_whole_and_rising
                records_time_must_increase allan_never_joins_across_flagged_records canlog_skips_and_reports_malformed_lines
                canlog_reports_swapped_records_as_out_of_order
                # issue 22 (probes_fds_paths_signals.py): file descriptors, pipes, paths and signals
                sweep_table_reader_exits_cleanly signals_repeated_rlg_run signals_repeated_rlg_sim
                signals_repeated_rlg_calib signals_repeated_rlg_allan signals_repeated_rlg_canlog
                signals_repeated_rlg_paper signals_repeated_rlg_sweep outputs_never_replace_inputs
                closed_standard_streams failing_messages_change_nothing pipeline_under_ctrl_c
                killed_runs_leftovers_are_named canlog_conflicting_duplicates command_line_refusals_exit_2
                sweep_options_and_outputs smaller_items)
    add_test(NAME robust.${probe} COMMAND ${_probes} ${probe})
    set_tests_properties(robust.${probe} PROPERTIES FIXTURES_REQUIRED "capture;robust" TIMEOUT 600
                         PASS_REGULAR_EXPRESSION "${probe}: ok"
                         ENVIRONMENT "RLG_PYTHON=${RLG_PYTHON};RLG_PLOTS_SCRIPT=${PROJECT_SOURCE_DIR}/host_tools/python/rlg_plots.py")
  endforeach()
  foreach(prog rlg-run rlg-sim rlg-paper rlg-canlog)
    add_test(NAME robust.interrupt.${prog}
             COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_interrupts.py $<TARGET_FILE_DIR:rlg-run>
                     ${out}/interrupts ${prog})
    set_tests_properties(robust.interrupt.${prog} PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "${prog}: ok")
  endforeach()
else()
  message(WARNING "no Python 3 interpreter: issue 12's probes and the interrupt tests are not run")
endif()

add_executable(test_calibration test_calibration.cpp)
target_link_libraries(test_calibration PRIVATE rlg_host rlg::firmware rlg::sim rlg_hal_sim GTest::gtest_main fmt::fmt)
rlg_project_options(test_calibration)
target_compile_options(test_calibration PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast)
gtest_discover_tests(test_calibration DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)

add_test(NAME rlg_calib.from_rlg_run COMMAND ${CMAKE_COMMAND} -E env
         sh -c "$<TARGET_FILE:rlg-run> --simulate paper -d 70 -o ${out}/cal_records.csv -q && $<TARGET_FILE:rlg-calib> ${out}/cal_records.csv --arcsec-per-count 0.60555 -o ${out}/calibration.json")
set_tests_properties(rlg_calib.from_rlg_run PROPERTIES
  PASS_REGULAR_EXPRESSION "lock-in 1[01][0-9]\\.[0-9]+ \\+- 0\\.[0-9]+ deg/h .*offset angle (29|30)\\.[0-9]+ \\+- 0\\.[0-9]+ deg")
add_test(NAME rlg_calib.bad_records COMMAND rlg-calib ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt)
set_tests_properties(rlg_calib.bad_records PROPERTIES PASS_REGULAR_EXPRESSION "bad records: .*CMakeLists.txt:2: expected the header")

add_executable(test_allan test_allan.cpp)
target_link_libraries(test_allan PRIVATE rlg_host GTest::gtest_main)
rlg_project_options(test_allan)
target_compile_options(test_allan PRIVATE -Wno-conversion -Wno-double-promotion)
gtest_discover_tests(test_allan DISCOVERY_TIMEOUT 60)

# One truth floor: rlg-paper and rlg-point give the same floor and ARW for the same run (issue 21, item 9).
add_test(NAME rlg_paper.same_floor_as_rlg_point
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_floor_agree.py $<TARGET_FILE:rlg-paper>
                 $<TARGET_FILE:rlg-point> ${out}/floor_agree -d 120)
set_tests_properties(rlg_paper.same_floor_as_rlg_point PROPERTIES PASS_REGULAR_EXPRESSION "floor_agree: ok")
add_test(NAME rlg_paper.short_experiment COMMAND rlg-paper -d 120 -o ${out}/paper)
set_tests_properties(rlg_paper.short_experiment PROPERTIES
  PASS_REGULAR_EXPRESSION "ARW before compensation, deg/rt h +[0-9.]+e-03 .*lock-in true, deg/h +109.00")

# The truth floor beside the result (issue 11, item 2): 3 min of paper-noisy at 2 MHz and at 1 MHz, 12 bit at
# 2 MHz; the ARW after compensation within 3 % of the floor by the IEEE 952 fit and by the slope line (G and the
# floor share the intrinsic noise, so the ratio is tight on a short run; README "rlg-paper" has the 10-min runs).
set(check_floor ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_paper_floor.py $<TARGET_FILE:rlg-paper>)
add_test(NAME rlg_paper.arw_on_the_truth_floor_2mhz COMMAND ${check_floor} ${out}/floor_2mhz --tol 0.03 -- -d 180)
add_test(NAME rlg_paper.arw_on_the_truth_floor_1mhz
         COMMAND ${check_floor} ${out}/floor_1mhz --tol 0.03 -- -d 180 --set adc.sample_rate_hz=1e6)
add_test(NAME rlg_paper.arw_on_the_truth_floor_12bit
         COMMAND ${check_floor} ${out}/floor_12bit --tol 0.03 -- -d 180 --set adc.bits=12)
set_tests_properties(rlg_paper.arw_on_the_truth_floor_2mhz rlg_paper.arw_on_the_truth_floor_1mhz
                     rlg_paper.arw_on_the_truth_floor_12bit PROPERTIES PASS_REGULAR_EXPRESSION "check_paper_floor: passed")

# Calibration on the 12-bit / 1 MHz gyro of issue 11 (3 LSB, 2 deg quadrature, lock-in 150 deg/h, offset
# angle 75 deg): 5 min of records give the lock-in within 0.5 % and the offset angle within 0.3 deg (item 4;
# measured 0.01-0.02 % and 0.02 deg over four seeds, README "rlg-calib").
add_test(NAME rlg_paper.calibration_12bit_1mhz_five_minutes
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_paper_calibration.py $<TARGET_FILE:rlg-paper>
                 ${out}/calib_12bit --lockin-pct 0.5 --offset-deg 0.3 -- -d 300 -s paper --set adc.bits=12
                 --set adc.sample_rate_hz=1e6 --set readout.ch1.noise_v_rms=0.00146484375
                 --set readout.ch2.noise_v_rms=0.00146484375 --set readout.quadrature_error_deg=2
                 --set lockin.rate_deg_per_h=150 --set readout.offset_angle_deg=75)
set_tests_properties(rlg_paper.calibration_12bit_1mhz_five_minutes PROPERTIES
                     PASS_REGULAR_EXPRESSION "check_paper_calibration: passed")

# The cross-check against allantools, with the project's Python environment.
if(EXISTS "${RLG_PYTHON}")
  add_test(NAME rlg_allan.equals_allantools_oadev
           COMMAND ${RLG_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_allantools.py $<TARGET_FILE:rlg-allan> ${out}/allantools)
  set_tests_properties(rlg_allan.equals_allantools_oadev PROPERTIES PASS_REGULAR_EXPRESSION "^1 passed, 0 failed|\n1 passed, 0 failed")
  # The IEEE 952 noise-term fit against allan-variance's NNLS estimate_parameters.
  add_test(NAME rlg_allan.fit_agrees_with_allan_variance
           COMMAND ${RLG_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_allan_variance.py $<TARGET_FILE:rlg-allan> ${out}/allan_variance)
  set_tests_properties(rlg_allan.fit_agrees_with_allan_variance PROPERTIES PASS_REGULAR_EXPRESSION "\n21 passed, 0 failed")
  # The DBC decodes the firmware's frames (cantools, python-can's log reader) to the firmware's records.
  add_test(NAME can_dbc.cantools_decodes_firmware_frames
           COMMAND ${RLG_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_cantools.py $<TARGET_FILE:rlg-run>
                   ${PROJECT_SOURCE_DIR}/firmware/rlg-lockin.dbc ${out}/cantools)
  set_tests_properties(can_dbc.cantools_decodes_firmware_frames PROPERTIES PASS_REGULAR_EXPRESSION "\n6 passed, 0 failed")
  # WAV (Python's wave module, and WAVE_FORMAT_EXTENSIBLE by hand) and .npy (numpy, versions 1.0-3.0) through the
  # firmware, bit-exact with the raw int16 samples; the bad ones refused naming the file and the field.
  add_test(NAME rlg_run.capture_formats_wav_npy
           COMMAND ${RLG_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_capture_formats.py $<TARGET_FILE:rlg-sim>
                   $<TARGET_FILE:rlg-run> ${out}/formats)
  set_tests_properties(rlg_run.capture_formats_wav_npy PROPERTIES PASS_REGULAR_EXPRESSION "\n34 passed, 0 failed")
  add_test(NAME rlg_paper.plots COMMAND rlg-paper -d 70 -o ${out}/paper_plots)
  set_tests_properties(rlg_paper.plots PROPERTIES PASS_REGULAR_EXPRESSION "fig5_allan.png")
else()
  message(WARNING "RLG_PYTHON (${RLG_PYTHON}) not found: the allantools cross-check and the plot test are not run "
                  "(create it: /usr/bin/python3 -m venv build/venv && build/venv/bin/pip install -r host_tools/python/requirements.txt)")
endif()

add_executable(test_acceptance test_acceptance.cpp)
target_link_libraries(test_acceptance PRIVATE rlg_host rlg::firmware rlg::sim rlg_hal_sim GTest::gtest_main)
rlg_project_options(test_acceptance)
target_compile_options(test_acceptance PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast)
# Three 30-min simulations in the drift test: 25-30 min of wall time on a shared 2-core machine under load;
# the timeout leaves room for that (the whole test command stays within 90 min).
gtest_discover_tests(test_acceptance DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 3000 LABELS slow)
