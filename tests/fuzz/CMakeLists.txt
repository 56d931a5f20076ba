# The fuzz targets' smoke run as a ctest test (20,000 executions each, 2,000
# of raw_capture, a whole pipeline run per input), when clang can link libFuzzer with ASan + UBSan
# (Debian 12: clang libclang-rt-14-dev). The full run, 1e6 executions per
# target: tests/fuzz/run-fuzzers.sh (README.md here). Added from
# tests/CMakeLists.txt with add_subdirectory(fuzz); the fuzzers themselves
# are the clang project in standalone/, built by the script.
find_program(RLG_FUZZ_CXX NAMES clang++-14 clang++)
set(_fuzz_ok FALSE)
if(RLG_FUZZ_CXX)
  set(_probe_dir ${CMAKE_BINARY_DIR}/fuzz-probe)
  file(MAKE_DIRECTORY ${_probe_dir})
  file(WRITE ${_probe_dir}/probe.cpp
       "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput(const std::uint8_t*, std::size_t) { return 0; }\n")
  execute_process(COMMAND ${RLG_FUZZ_CXX} -fsanitize=fuzzer,address,undefined ${_probe_dir}/probe.cpp -o ${_probe_dir}/probe
                  RESULT_VARIABLE _probe_rc OUTPUT_QUIET ERROR_QUIET)
  if(_probe_rc EQUAL 0)
    set(_fuzz_ok TRUE)
  endif()
endif()
if(_fuzz_ok)
  add_test(NAME fuzz.smoke
           COMMAND sh ${CMAKE_CURRENT_LIST_DIR}/run-fuzzers.sh --runs 20000 --slow-runs 2000 --cxx ${RLG_FUZZ_CXX}
                   --build-dir ${CMAKE_BINARY_DIR}/fuzz)
  set_tests_properties(fuzz.smoke PROPERTIES TIMEOUT 1500
    PASS_REGULAR_EXPRESSION "all 8 fuzz targets: no crash, no sanitizer report \\(20000 runs each, raw_capture 2000\\)")
else()
  message(WARNING "clang++ with libFuzzer (${RLG_FUZZ_CXX}) cannot link -fsanitize=fuzzer,address,undefined: the fuzz "
                  "smoke test is not run (apt-get install clang libclang-rt-14-dev)")
endif()
