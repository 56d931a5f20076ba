# The Cortex-M4F image under QEMU (hal/mps2_an386 on hal/cortex_m): the host builds it with the
# cross toolchain (an external project in this build tree), runs it on
# simulated captures and compares its outputs byte for byte with the same job
# built for the host; and counts its instructions per sample pair.
#
# Needs gcc-arm-none-eabi, libnewlib-arm-none-eabi,
# libstdc++-arm-none-eabi-newlib and qemu-system-arm (see README). Without
# them the tests are still registered and fail, saying what is missing,
# unless RLG_TARGET_TESTS is OFF.
option(RLG_TARGET_TESTS "Build the Cortex-M4F image and run it under QEMU in the tests" ON)
if(NOT RLG_TARGET_TESTS)
  return()
endif()

set(out ${CMAKE_CURRENT_BINARY_DIR})

# The image's job on the host (rlg-capture-run) is built in tests/golden.

# The instruction counter (a QEMU TCG plugin, host shared object).
add_library(insn_count MODULE insn_count_plugin.cpp)
set_target_properties(insn_count PROPERTIES CXX_VISIBILITY_PRESET hidden PREFIX lib)
rlg_project_options(insn_count)
# Loaded into QEMU with dlopen: never sanitized (the debug preset's ASan
# runtime would have to come first in QEMU's library list).
target_compile_options(insn_count PRIVATE -Wno-old-style-cast -fno-sanitize=all)
target_link_options(insn_count PRIVATE -fno-sanitize=all)

find_program(RLG_ARM_GXX arm-none-eabi-g++)
find_program(RLG_QEMU_ARM qemu-system-arm)
find_package(Python3 COMPONENTS Interpreter)
set(missing "")
foreach(tool RLG_ARM_GXX RLG_QEMU_ARM Python3_EXECUTABLE)
  if(NOT ${tool})
    list(APPEND missing ${tool})
  endif()
endforeach()
if(missing)
  string(JOIN ", " missing_text ${missing})
  message(WARNING "Cortex-M4F tests: not found: ${missing_text}. Install gcc-arm-none-eabi binutils-arm-none-eabi "
                  "libnewlib-arm-none-eabi libstdc++-arm-none-eabi-newlib qemu-system-arm python3, or configure "
                  "with -DRLG_TARGET_TESTS=OFF.")
  add_test(NAME target.tools_present COMMAND ${CMAKE_COMMAND} -E echo "missing: ${missing_text}")
  set_tests_properties(target.tools_present PROPERTIES FAIL_REGULAR_EXPRESSION "missing")
  return()
endif()

# The image, cross-built into this build tree with the project's toolchain
# file (the same configuration as the cortex-m4f preset). Rebuilt whenever
# the host build runs; Ninja inside finds nothing to do when nothing changed.
include(ExternalProject)
set(cm_build ${CMAKE_BINARY_DIR}/cortex-m4f)
set(image ${cm_build}/hal/mps2_an386/rlg-mps2-an386.elf)
ExternalProject_Add(cortex_m4f_image
  SOURCE_DIR ${PROJECT_SOURCE_DIR}
  BINARY_DIR ${cm_build}
  CMAKE_GENERATOR Ninja
  CMAKE_ARGS -DCMAKE_TOOLCHAIN_FILE=${PROJECT_SOURCE_DIR}/cmake/arm-none-eabi.cmake -DCMAKE_BUILD_TYPE=Release
  BUILD_COMMAND ${CMAKE_COMMAND} --build ${cm_build} -j 2
  BUILD_ALWAYS ON
  INSTALL_COMMAND ""
  BUILD_BYPRODUCTS ${image}
  USES_TERMINAL_BUILD ON)

set(compare ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/qemu_vs_host.py
    --qemu ${RLG_QEMU_ARM} --image ${image} --host $<TARGET_FILE:rlg-capture-run>)

# ---- captures: the golden cases' (tests/golden), shared by the tests below ----
set(caps ${RLG_GOLDEN_CAPTURES})
set(golden ${PROJECT_SOURCE_DIR}/tests/golden)

# ---- the image under QEMU and its host twin: identical records and CAN logs,
# both equal to the committed golden files ----
# paper: 4 s, 100 records/s, classic CAN frames; no fault flag after start-up.
add_test(NAME target.qemu_vs_host.paper
         COMMAND ${compare} --capture ${caps}/paper/capture.json --out ${out}/cmp_paper --golden ${golden}/paper
                 --min-records 398 rate_millihz=100000)
# ADC clipping (photodiode 1 beyond the +-1 V range): 1000 records/s, CAN FD.
# The last records of the 3 s wait for the signal monitor's verdicts (two
# spans, 6,144 samples: 3 periods at 1000 records/s), so 2995 of 2999 leave.
add_test(NAME target.qemu_vs_host.adc_clip
         COMMAND ${compare} --capture ${caps}/adc_clip/capture.json --out ${out}/cmp_adc_clip --golden ${golden}/adc_clip
                 --min-records 2995 --expect-flags 0x0001 rate_millihz=1000000 frames=fd)
# The dither stopped: no turnarounds, records from the raw counter.
add_test(NAME target.qemu_vs_host.dither_stopped
         COMMAND ${compare} --capture ${caps}/dither_stopped/capture.json --out ${out}/cmp_dither_stopped
                 --golden ${golden}/dither_stopped --min-records 298 --expect-flags 0x0208 rate_millihz=100000)
# The rate-envelope noise-injection model at 1 MHz.
add_test(NAME target.qemu_vs_host.rate_envelope_1mhz
         COMMAND ${compare} --capture ${caps}/rate_envelope_1mhz/capture.json --out ${out}/cmp_rate_envelope_1mhz
                 --golden ${golden}/rate_envelope_1mhz --min-records 398 rate_millihz=100000)
foreach(c paper adc_clip dither_stopped rate_envelope_1mhz)
  set_tests_properties(target.qemu_vs_host.${c} PROPERTIES FIXTURES_REQUIRED golden_capture_${c})
endforeach()

# ---- bad input is refused with its reason, and the exit code reaches QEMU's ----
file(WRITE ${out}/six_bytes.bin "abcdef")    # not a whole number of sample pairs
file(WRITE ${out}/left_justified.bin "abcd")  # one pair, codes 0x6261 and 0x6463: beyond 14 bits
set(image_only ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/qemu_vs_host.py --qemu ${RLG_QEMU_ARM} --image ${image})
add_test(NAME target.qemu.bad_bits COMMAND ${image_only} --expect-rc 2 --expect-message "adc_bits out of range \\[8, 16\\]"
         capture=${out}/six_bytes.bin records=${out}/bad.csv bits=17)
add_test(NAME target.qemu.missing_capture COMMAND ${image_only} --expect-rc 1
         --expect-message "nothing_here.bin: cannot open the capture" capture=${out}/nothing_here.bin records=${out}/bad.csv)
add_test(NAME target.qemu.partial_pair COMMAND ${image_only} --expect-rc 2
         --expect-message "six_bytes.bin: 6 bytes is not a whole, non-zero number of sample pairs"
         capture=${out}/six_bytes.bin records=${out}/bad.csv)
add_test(NAME target.qemu.code_out_of_range COMMAND ${image_only} --expect-rc 2
         --expect-message "sample pair 0, channel 1: code 25185 outside the 14-bit range \\[-8192, 8191\\]"
         capture=${out}/left_justified.bin records=${out}/bad.csv)
add_test(NAME target.qemu.unknown_argument COMMAND ${image_only} --expect-rc 2
         --expect-message "unknown argument \"speed=3\"" capture=${out}/six_bytes.bin records=${out}/bad.csv speed=3)

# ---- the post-link check refuses images with the heap or exceptions ----
# CMake wraps the message at spaces, so the patterns allow a line break at each.
foreach(probe heap exceptions)
  add_test(NAME target.heap_check.${probe} COMMAND ${CMAKE_COMMAND} --build ${cm_build} --target rlg-probe-${probe})
endforeach()
string(REPLACE " " "[ \n]+" refusal "the image links the heap or C\\+\\+ exception machinery:")
set_tests_properties(target.heap_check.heap PROPERTIES PASS_REGULAR_EXPRESSION "rlg-probe-heap.elf:[ \n]+${refusal}.*malloc")
set_tests_properties(target.heap_check.exceptions PROPERTIES
  PASS_REGULAR_EXPRESSION "rlg-probe-exceptions.elf:[ \n]+${refusal}.*__cxa_throw")
set_tests_properties(target.heap_check.heap target.heap_check.exceptions PROPERTIES RESOURCE_LOCK cortex_m4f_build)

# ---- the per-sample budget: exact instruction counts on the M4 image ----
# tests/target/m4_budget.py (README "Benchmarks"). Issue 11's harmonic
# turnaround estimator (+-340 us, every 4th sample, integer solve) raised the
# steady state from 40.82 to 43.22 instructions per pair on the paper capture
# (exact count); the bound asserted is that with 2 % margin, inside issue 11's
# budget of 50, and the worst 1024-pair block must stay within 75 % of its
# 512 us at 240 MHz (measured 72 %).
set(rlg_m4_max_instructions_per_pair 44.0)
set(rlg_m4_max_worst_block_percent 75)
find_program(RLG_ARM_NM arm-none-eabi-nm REQUIRED)
add_test(NAME target.bench.m4_instructions_per_pair
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/m4_budget.py --qemu ${RLG_QEMU_ARM} --image ${image}
                 --plugin $<TARGET_FILE:insn_count> --nm ${RLG_ARM_NM}
                 --map ${cm_build}/hal/mps2_an386/rlg-mps2-an386.map --capture ${caps}/paper/capture.json
                 --max ${rlg_m4_max_instructions_per_pair} --target 50 --assert-target
                 --max-worst-percent ${rlg_m4_max_worst_block_percent} --profile 10 --work ${out}/bench)
set_tests_properties(target.bench.m4_instructions_per_pair PROPERTIES FIXTURES_REQUIRED golden_capture_paper LABELS bench)
