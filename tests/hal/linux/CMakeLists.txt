# Unit tests of the Linux binding (hal/linux) and of rlg-gyrod that need no
# kernel device: the wire protocol, the ADC source on a fake front end, the
# DRDY logic, the CAN link's error paths, each libgpiod backend, the
# daemon's configuration and its loop. The kernel-interface tests run in the
# VM (tests/vm).
function(rlg_linux_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE rlg_hal_linux GTest::gtest_main)
  rlg_project_options(${name})
  target_compile_options(${name} PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

rlg_linux_test(test_adc_frame test_adc_frame.cpp)
rlg_linux_test(test_adc_source test_adc_source.cpp)
target_link_libraries(test_adc_source PRIVATE rlg::sim rlg_hal_sim rlg_host)
rlg_linux_test(test_data_ready test_data_ready.cpp)
rlg_linux_test(test_can_link test_can_link.cpp)
rlg_linux_test(test_realtime test_realtime.cpp)

# One test program per libgpiod variant built (a program can hold only one).
get_property(variants GLOBAL PROPERTY RLG_GPIOD_VARIANTS)
foreach(v IN LISTS variants)
  rlg_linux_test(test_gpiod_backend_v${v} test_gpiod_backend.cpp)
  target_link_libraries(test_gpiod_backend_v${v} PRIVATE rlg_hal_linux_gpiod${v})
endforeach()

# rlg-gyrod: configuration and the loop on fakes.
if(TARGET rlg_gyrod_core)
  rlg_linux_test(test_gyrod_config test_gyrod_config.cpp)
  target_link_libraries(test_gyrod_config PRIVATE rlg_gyrod_core)
  rlg_linux_test(test_gyrod test_gyrod.cpp)
  target_link_libraries(test_gyrod PRIVATE rlg_gyrod_core rlg::sim rlg_hal_sim)
endif()
# The full-rate load test (issue 15): the daemon's block path at 2 MSPS on
# this machine against an in-process front-end emulator (the VM test's
# device model, clocked from CLOCK_MONOTONIC), under stress-ng, once with
# default scheduling and once with SCHED_FIFO + mlockall (skipped, exit 77,
# when not permitted). 20 s per mode here; the README gives the 10-minute
# command and its result. It asserts accounting (every block, every flag,
# every record), not latency, so a loaded CI machine only loses blocks.
# Labelled slow too: the sanitizer preset leaves it out (real time under ASan
# measures ASan).
if(TARGET rlg_gyrod_core)
  find_package(Threads REQUIRED)
  add_executable(rlg-gyrod-load load/gyrod_load.cpp load/emulated_front_end.cpp)
  target_include_directories(rlg-gyrod-load PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/load)
  target_link_libraries(rlg-gyrod-load PRIVATE rlg_gyrod_core rlg_vm_adc_model rlg::sim CLI11::CLI11 fmt::fmt
                        nlohmann_json::nlohmann_json Threads::Threads)
  rlg_project_options(rlg-gyrod-load)
  target_compile_options(rlg-gyrod-load PRIVATE -Wno-old-style-cast -Wno-conversion -Wno-double-promotion)
  foreach(mode default fifo)
    add_test(NAME gyrod_load_20s.${mode} COMMAND rlg-gyrod-load --duration 20 --modes ${mode} --fifo-blocks 4
                                                 --json ${CMAKE_CURRENT_BINARY_DIR}/gyrod_load_20s_${mode}.json)
    # RUN_SERIAL: it loads every core on purpose, and other tests would disturb it.
    set_tests_properties(gyrod_load_20s.${mode} PROPERTIES LABELS "load;slow" RUN_SERIAL TRUE TIMEOUT 180
                         SKIP_RETURN_CODE 77)
  endforeach()
  # Without the privilege the real-time mode is skipped (77) with the reason:
  # shown by dropping root's to nobody's (needs root to drop them).
  add_test(NAME gyrod_load.fifo_skipped_without_privilege
           COMMAND sh -c "if [ \"$(id -u)\" -ne 0 ] || ! command -v setpriv >/dev/null; then echo 'needs root and setpriv to drop the privilege'; exit 77; fi; setpriv --reuid=65534 --regid=65534 --clear-groups --inh-caps=-all --bounding-set=-all $<TARGET_FILE:rlg-gyrod-load> -d 1 -m fifo --no-stress --loop-s 0.5; test $? -eq 77")
  set_tests_properties(gyrod_load.fifo_skipped_without_privilege PROPERTIES LABELS "load" SKIP_RETURN_CODE 77
    PASS_REGULAR_EXPRESSION "SKIPPED: SCHED_FIFO \\+ mlockall not permitted here: realtime.policy: SCHED_FIFO priority 50 refused \\(Operation not permitted\\): it needs CAP_SYS_NICE .*RLIMIT_RTPRIO >= 50 \\(it is 0\\)")
endif()
if(TARGET test_gyrod_config)
  target_compile_definitions(test_gyrod_config PRIVATE RLG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The program as a user runs it (no devices on the host: the start-up
# refusals and the configuration paths), and its install rules.
if(TARGET rlg-gyrod)
  set(out ${CMAKE_CURRENT_BINARY_DIR})
  add_test(NAME rlg_gyrod.check_shipped_config
           COMMAND rlg-gyrod --check-config -c ${PROJECT_SOURCE_DIR}/host_tools/rlg-gyrod/packaging/rlg-gyrod.json)
  set_tests_properties(rlg_gyrod.check_shipped_config PROPERTIES
    PASS_REGULAR_EXPRESSION "\"interface\": \"can0\".*bus load: 10\\.8 % of the CAN bus at 1000000 bit/s \\(100 records/s")
  # Exit code 2 and the field named, with the option it came from.
  add_test(NAME rlg_gyrod.bad_option_value
           COMMAND sh -c "$<TARGET_FILE:rlg-gyrod> --bits 20 2>&1; test $? -eq 2")
  set_tests_properties(rlg_gyrod.bad_option_value PROPERTIES
    PASS_REGULAR_EXPRESSION "^<3>invalid configuration: adc.bits \\(from --bits\\): 20 is out of range \\[8, 16\\]")
  # The real-time options land in their fields (what the unit's ExecStart passes).
  add_test(NAME rlg_gyrod.realtime_options
           COMMAND rlg-gyrod --check-config --sched fifo --priority 50 --mlockall --cpu 1)
  set_tests_properties(rlg_gyrod.realtime_options PROPERTIES
    PASS_REGULAR_EXPRESSION "\"realtime\": {\n *\"cpu\": 1,\n *\"lock_memory\": true,\n *\"policy\": \"fifo\",\n *\"priority\": 50")
  add_test(NAME rlg_gyrod.fifo_without_priority
           COMMAND sh -c "$<TARGET_FILE:rlg-gyrod> --sched fifo 2>&1; test $? -eq 2")
  set_tests_properties(rlg_gyrod.fifo_without_priority PROPERTIES
    PASS_REGULAR_EXPRESSION "realtime.priority: SCHED_FIFO needs a priority")
  add_test(NAME rlg_gyrod.missing_config_file
           COMMAND sh -c "$<TARGET_FILE:rlg-gyrod> -c ${out}/no-such.json 2>&1; test $? -eq 2")
  set_tests_properties(rlg_gyrod.missing_config_file PROPERTIES
    PASS_REGULAR_EXPRESSION "no-such.json: cannot open the configuration file")
  # No spidev node on the host: exit 3 with the node named (after the bus-load note).
  add_test(NAME rlg_gyrod.missing_spidev
           COMMAND sh -c "$<TARGET_FILE:rlg-gyrod> --spi-device ${out}/spidev9.9 -r 1000 2>&1; test $? -eq 3")
  set_tests_properties(rlg_gyrod.missing_spidev PROPERTIES
    PASS_REGULAR_EXPRESSION "<4>records take 108\\.0 % of the CAN bus.*<3>ADC: .*spidev9\\.9: open: No such file or directory")
  get_property(variants GLOBAL PROPERTY RLG_GPIOD_VARIANTS)
  foreach(v IN LISTS variants)
    if(TARGET rlg-gyrod-gpiod${v})
      add_test(NAME rlg_gyrod.gpiod${v}_variant COMMAND rlg-gyrod-gpiod${v} --version)
      set_tests_properties(rlg_gyrod.gpiod${v}_variant PROPERTIES PASS_REGULAR_EXPRESSION "v${v} API")
    endif()
  endforeach()
  add_test(NAME rlg_gyrod.install
           COMMAND sh -c "rm -rf ${out}/prefix && ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${out}/prefix --component rlg-gyrod >/dev/null && cd ${out}/prefix && ls bin/rlg-gyrod etc/rlg-gyrod/rlg-gyrod.json lib/systemd/system/rlg-gyrod.service share/doc/rlg-gyrod/README.md share/doc/rlg-gyrod/adc-wire-protocol.md && grep ExecStart lib/systemd/system/rlg-gyrod.service")
  set_tests_properties(rlg_gyrod.install PROPERTIES
    PASS_REGULAR_EXPRESSION "ExecStart=/.*/bin/rlg-gyrod --config /.*/etc/rlg-gyrod/rlg-gyrod.json")
endif()

# The binding on real kernel interfaces, in the VM of tests/vm: both
# libgpiod variants on gpio-sim, the CUSE spidev emulator, vcan0 classic
# and FD, faults and outages (vm/binding.sh), judged against the in-process
# run by vm/check_binding.py. Registered at the end of tests/, once
# tests/vm has defined rlg_add_vm_test().
set_property(GLOBAL PROPERTY RLG_LINUX_TEST_DIR ${CMAKE_CURRENT_SOURCE_DIR})
function(rlg_linux_vm_tests)
  if(NOT COMMAND rlg_add_vm_test OR NOT TARGET rlg-adc-emu OR NOT TARGET rlg-gyrod OR NOT TARGET rlg-gyrod-gpiod2 OR NOT TARGET rlg-canlog)
    return()
  endif()
  get_property(available GLOBAL PROPERTY RLG_VM_AVAILABLE)
  if(NOT available)
    return()
  endif()
  find_program(RLG_CANDUMP candump)
  if(NOT RLG_CANDUMP)
    if(DEFINED ENV{CI})
      message(FATAL_ERROR "tests/hal/linux: candump not found (Debian package can-utils) for vm_gyrod_binding")
    endif()
    message(WARNING "tests/hal/linux: vm_gyrod_binding not added, candump missing (Debian package can-utils)")
    return()
  endif()
  get_property(src GLOBAL PROPERTY RLG_LINUX_TEST_DIR)
  set(d ${CMAKE_CURRENT_BINARY_DIR}/vm_gyrod_binding_inputs)
  # 0.6 s of the noisy paper gyro (crossings from 0.35 s on) and what the
  # firmware makes of it in-process: records and record frames.
  add_test(NAME vm_gyrod_binding_inputs
           COMMAND sh -c "rm -rf ${d} && mkdir -p ${d} && $<TARGET_FILE:rlg-sim> -s paper-noisy -d 0.6 -o ${d}/capture -q >/dev/null && $<TARGET_FILE:rlg-run> --capture ${d}/capture/capture.json -r 100 -o ${d}/ref.csv --candump ${d}/ref_classic.log -q && $<TARGET_FILE:rlg-run> --capture ${d}/capture/capture.json -r 100 -o ${d}/ref_fd.csv --candump ${d}/ref_fd.log --can-fd -q")
  set_tests_properties(vm_gyrod_binding_inputs PROPERTIES FIXTURES_SETUP vm_gyrod_binding_inputs LABELS vm)
  rlg_add_vm_test(NAME vm_gyrod_binding PAYLOAD ${src}/vm/binding.sh
                  BINS rlg-adc-emu rlg-gyrod rlg-gyrod-gpiod2 rlg-canlog ${RLG_CANDUMP}
                  FILES ${d}/capture TIMEOUT 240 FIXTURES_REQUIRED vm_gyrod_binding_inputs)
  if(TEST vm_gyrod_binding)
    set_property(TEST vm_gyrod_binding APPEND PROPERTY FIXTURES_SETUP vm_gyrod_binding_run)
    add_test(NAME vm_gyrod_binding_check
             COMMAND /usr/bin/python3 ${src}/vm/check_binding.py ${CMAKE_CURRENT_BINARY_DIR}/vm_gyrod_binding/guest
                     ${d}/ref.csv ${d}/ref_classic.log ${d}/ref_fd.log)
    set_tests_properties(vm_gyrod_binding_check PROPERTIES FIXTURES_REQUIRED "vm_gyrod_binding_run;vm_gyrod_binding_inputs" LABELS vm
                         PASS_REGULAR_EXPRESSION "all checks passed")
  endif()
endfunction()
cmake_language(DEFER DIRECTORY ${PROJECT_SOURCE_DIR}/tests CALL rlg_linux_vm_tests)
