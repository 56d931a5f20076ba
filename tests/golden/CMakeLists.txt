# Golden record files (tests/golden/README.md): the firmware's records and CAN
# frames on four fixed captures, committed, and reproduced byte for byte by
# the host build of the Cortex-M image's job (rlg-capture-run), by rlg-run,
# and (tests/target) by the image under QEMU.
set(out ${CMAKE_CURRENT_BINARY_DIR})
set(golden ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# The image's job on the host: the same runner and firmware sources, stdio I/O.
set(board ${PROJECT_SOURCE_DIR}/hal/mps2_an386)
add_executable(rlg-capture-run capture_run_host.cpp ${board}/capture_runner.cpp)
target_include_directories(rlg-capture-run PRIVATE ${board}/include)
target_link_libraries(rlg-capture-run PRIVATE rlg::firmware rlg_hal)
target_compile_options(rlg-capture-run PRIVATE -fno-exceptions -fno-rtti)
rlg_project_options(rlg-capture-run)

# ---- the captures (rlg-sim is deterministic: same scenario and seed, same bytes) ----
# paper: the paper's gyro, 4 s. adc_clip: photodiode 1 beyond the +-1 V range.
# dither_stopped: no dither, no noise injection. rate_envelope_1mhz: the other
# noise-injection model at half the sample rate.
set(RLG_GOLDEN_CASES paper adc_clip dither_stopped rate_envelope_1mhz CACHE INTERNAL "golden record cases")
set(RLG_GOLDEN_CAPTURES ${out} CACHE INTERNAL "folder of the golden cases' captures (<case>/capture.json)")
set(sim_paper -d 4)
set(sim_adc_clip -d 3 --set readout.ch1.amplitude_v=1.15)
set(sim_dither_stopped -d 3 --set dither.peak_beat_hz=0 --set dither.noise_injection.sigma_percent=0)
set(sim_rate_envelope_1mhz -d 4 --set dither.noise_injection.model=rate_envelope --set adc.sample_rate_hz=1000000)
# What each case runs: records per second and CAN frame format.
set(runner_paper rate_millihz=100000)
set(runner_adc_clip rate_millihz=1000000 frames=fd)
set(runner_dither_stopped rate_millihz=100000)
set(runner_rate_envelope_1mhz rate_millihz=100000)
set(run_paper -r 100)
set(run_adc_clip -r 1000 --can-fd)
set(run_dither_stopped -r 100)
set(run_rate_envelope_1mhz -r 100)

set(check ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_golden.py)
foreach(c ${RLG_GOLDEN_CASES})
  add_test(NAME golden.capture.${c} COMMAND rlg-sim ${sim_${c}} -o ${out}/${c} -q)
  set_tests_properties(golden.capture.${c} PROPERTIES FIXTURES_SETUP golden_capture_${c})
  add_test(NAME golden.runner.${c}
           COMMAND ${check} runner --runner $<TARGET_FILE:rlg-capture-run> --capture ${out}/${c}/capture.json
                   --golden ${golden}/${c} ${runner_${c}})
  add_test(NAME golden.rlg_run.${c}
           COMMAND ${check} rlg-run --rlg-run $<TARGET_FILE:rlg-run> --capture ${out}/${c}/capture.json
                   --golden ${golden}/${c} -- ${run_${c}})
  set_tests_properties(golden.runner.${c} golden.rlg_run.${c} PROPERTIES FIXTURES_REQUIRED golden_capture_${c})
endforeach()
# The same records whatever blocks the ADC delivers: rlg-run --block-pairs
# as the STM32H7 (512) reads, and a length that tiles nothing (7), on the
# paper and the clipped capture (whose bits are charged at their samples).
foreach(c paper adc_clip)
  foreach(b 7 512)
    add_test(NAME golden.rlg_run.${c}_blocks_${b}
             COMMAND ${check} rlg-run --rlg-run $<TARGET_FILE:rlg-run> --capture ${out}/${c}/capture.json
                     --golden ${golden}/${c} --work ${out}/${c}_blocks_${b} -- ${run_${c}} --block-pairs ${b})
    set_tests_properties(golden.rlg_run.${c}_blocks_${b} PROPERTIES FIXTURES_REQUIRED golden_capture_${c})
  endforeach()
endforeach()
# On-device estimation and eq. 6 in the firmware: a and b solved from the
# first 100 records (4 slices), G compensated from then on.
add_test(NAME golden.rlg_run.paper_estimate
         COMMAND ${check} rlg-run --rlg-run $<TARGET_FILE:rlg-run> --capture ${out}/paper/capture.json
                 --golden ${golden}/paper_estimate --work ${out}/paper_estimate -- -r 100 --estimate 100 --estimate-slices 4)
set_tests_properties(golden.rlg_run.paper_estimate PROPERTIES FIXTURES_REQUIRED golden_capture_paper)

# Regenerate every golden file from this build (a change meant to alter records only):
#   cmake --build build/release --target regenerate-golden
set(regen "")
foreach(c ${RLG_GOLDEN_CASES})
  list(APPEND regen
       COMMAND $<TARGET_FILE:rlg-sim> ${sim_${c}} -o ${out}/${c} -q
       COMMAND ${check} runner --runner $<TARGET_FILE:rlg-capture-run> --capture ${out}/${c}/capture.json
               --golden ${golden}/${c} --regenerate ${runner_${c}}
       COMMAND ${check} rlg-run --rlg-run $<TARGET_FILE:rlg-run> --capture ${out}/${c}/capture.json
               --golden ${golden}/${c} --regenerate -- ${run_${c}})
endforeach()
add_custom_target(regenerate-golden ${regen}
  COMMAND ${check} rlg-run --rlg-run $<TARGET_FILE:rlg-run> --capture ${out}/paper/capture.json
          --golden ${golden}/paper_estimate --work ${out}/paper_estimate --regenerate -- -r 100 --estimate 100 --estimate-slices 4
  DEPENDS rlg-sim rlg-run rlg-capture-run VERBATIM)
