# Tests on real kernel interfaces (vcan, gpio-sim, a CUSE spidev) inside a
# QEMU VM running Debian's kernel; see README.md. The device model of the ADC
# emulator builds everywhere and has a host unit test; the emulator itself
# needs libfuse3-dev, the guest programs libgpiod-dev, the VM test qemu.

# Device side of hal/adc-wire-protocol.md and spidev's ioctl rounds (no FUSE).
add_library(rlg_vm_adc_model STATIC adc_emulator/adc_device.cpp adc_emulator/spidev_model.cpp)
target_include_directories(rlg_vm_adc_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/adc_emulator)
rlg_project_options(rlg_vm_adc_model)

add_executable(test_adc_emulator test_adc_emulator.cpp)
target_link_libraries(test_adc_emulator PRIVATE rlg_vm_adc_model GTest::gtest_main)
rlg_project_options(test_adc_emulator)
target_compile_options(test_adc_emulator PRIVATE -Wno-conversion -Wno-old-style-cast)
gtest_discover_tests(test_adc_emulator DISCOVERY_TIMEOUT 60)

# Both ends of the wire protocol agree: the emulator's encoder against the
# bindings' shared codec (hal/adc_wire).
if(TARGET rlg_hal_adc_wire)
  add_executable(test_adc_frame_crosscheck test_adc_frame_crosscheck.cpp)
  target_link_libraries(test_adc_frame_crosscheck PRIVATE rlg_hal_adc_wire GTest::gtest_main)
  rlg_project_options(test_adc_frame_crosscheck)
  target_compile_options(test_adc_frame_crosscheck PRIVATE -Wno-conversion)
  gtest_discover_tests(test_adc_frame_crosscheck DISCOVERY_TIMEOUT 60)
endif()

# rlg_add_vm_test(NAME name PAYLOAD script [BINS target-or-path...]
#                 [FILES path...] [ENV NAME=VALUE...] [MODULES module...]
#                 [TIMEOUT s] [MEM MB] [FIXTURES_REQUIRED fixture...] [LABELS label...])
# A ctest that boots the VM with the binaries (targets or paths; shared
# libraries come along) in /opt/rlg/bin, the files in /opt/rlg/in and the
# payload; passes when the payload exits 0. The guest's /out ends up in
# <build>/<dir>/<name>/guest, the console in .../serial.log. See README.md.
# Adds nothing (with a warning) when the VM prerequisites are missing.
function(rlg_add_vm_test)
  cmake_parse_arguments(PARSE_ARGV 0 VT "" "NAME;PAYLOAD;TIMEOUT;MEM"
                        "BINS;FILES;ENV;MODULES;FIXTURES_REQUIRED;LABELS")
  if(NOT VT_NAME OR NOT VT_PAYLOAD)
    message(FATAL_ERROR "rlg_add_vm_test: NAME and PAYLOAD are required")
  endif()
  get_property(available GLOBAL PROPERTY RLG_VM_AVAILABLE)
  if(NOT available)
    message(WARNING "rlg_add_vm_test(${VT_NAME}): not added, the VM prerequisites are missing")
    return()
  endif()
  get_property(cache GLOBAL PROPERTY RLG_VM_CACHE_DIR)
  get_property(harness GLOBAL PROPERTY RLG_VM_HARNESS)
  if(NOT VT_TIMEOUT)
    set(VT_TIMEOUT 300)
  endif()
  # Sanitizer builds (the debug preset: -O0, ASan, UBSan) run far slower in
  # the guest: vm_gyrod_binding's daemon takes 56 s for its 0.6 s capture.
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize=")
    math(EXPR VT_TIMEOUT "${VT_TIMEOUT} * 4")
  endif()
  set(args --cache ${cache} --timeout ${VT_TIMEOUT} --payload ${VT_PAYLOAD}
      --out-dir ${CMAKE_CURRENT_BINARY_DIR}/${VT_NAME})
  if(VT_MEM)
    list(APPEND args --mem ${VT_MEM})
  endif()
  foreach(b IN LISTS VT_BINS)
    if(TARGET ${b})
      list(APPEND args --bin $<TARGET_FILE:${b}>)
    else()
      list(APPEND args --bin ${b})
    endif()
  endforeach()
  foreach(f IN LISTS VT_FILES)
    list(APPEND args --file ${f})
  endforeach()
  foreach(e IN LISTS VT_ENV)
    list(APPEND args --env ${e})
  endforeach()
  foreach(m IN LISTS VT_MODULES)
    list(APPEND args --module ${m})
  endforeach()
  add_test(NAME ${VT_NAME} COMMAND ${harness} ${args})
  math(EXPR ctest_timeout "${VT_TIMEOUT} + 60")
  # One VM at a time: each takes a core under TCG, and CI has two.
  set_tests_properties(${VT_NAME} PROPERTIES LABELS "vm;${VT_LABELS}" TIMEOUT ${ctest_timeout}
                       RESOURCE_LOCK rlg_vm FIXTURES_REQUIRED "vm_kernel;${VT_FIXTURES_REQUIRED}")
endfunction()
set_property(GLOBAL PROPERTY RLG_VM_HARNESS ${CMAKE_CURRENT_SOURCE_DIR}/run-vm.sh)
set_property(GLOBAL PROPERTY RLG_VM_AVAILABLE FALSE)

# In CI a missing prerequisite is an error, never a silently skipped test.
set(_vm_missing "")
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(RLG_FUSE3 IMPORTED_TARGET fuse3>=3.10)
  pkg_check_modules(RLG_GPIOD1 IMPORTED_TARGET libgpiod>=1.6)
endif()
find_library(RLG_FUSE3_STATIC NAMES libfuse3.a)
if(NOT RLG_FUSE3_FOUND OR NOT RLG_FUSE3_STATIC)
  list(APPEND _vm_missing "libfuse3-dev (libfuse3.a)")
endif()
if(NOT RLG_GPIOD1_FOUND)
  list(APPEND _vm_missing "libgpiod-dev")
endif()
if(RLG_GPIOD1_FOUND AND RLG_GPIOD1_VERSION VERSION_GREATER_EQUAL 2)
  list(APPEND _vm_missing "libgpiod v1 (found ${RLG_GPIOD1_VERSION}; the smoke test's gpio check uses the v1 API)")
endif()
foreach(prog qemu-system-x86_64 busybox cpio depmod modprobe dpkg-deb apt-get make gcc-12 xz readelf)
  string(MAKE_C_IDENTIFIER "RLG_PROG_${prog}" _var)
  find_program(${_var} ${prog} PATHS /usr/sbin /sbin)
  if(NOT ${_var})
    list(APPEND _vm_missing "${prog}")
  endif()
endforeach()
if(_vm_missing)
  list(JOIN _vm_missing ", " _vm_missing_text)
  if(DEFINED ENV{CI})
    message(FATAL_ERROR "tests/vm: missing ${_vm_missing_text} (see tests/vm/README.md for the packages)")
  endif()
  message(WARNING "tests/vm: the VM tests are not built, missing: ${_vm_missing_text}")
  return()
endif()

set_property(GLOBAL PROPERTY RLG_VM_AVAILABLE TRUE)
find_package(Threads REQUIRED)

# The ADC emulator (CUSE server), libfuse3 linked statically.
add_executable(rlg-adc-emu adc_emulator/main.cpp)
target_include_directories(rlg-adc-emu PRIVATE ${RLG_FUSE3_INCLUDE_DIRS})
target_link_libraries(rlg-adc-emu PRIVATE rlg_vm_adc_model rlg_hal_replay CLI11::CLI11 fmt::fmt
                      nlohmann_json::nlohmann_json ${RLG_FUSE3_STATIC} Threads::Threads ${CMAKE_DL_LIBS} rt)
rlg_project_options(rlg-adc-emu)
target_compile_options(rlg-adc-emu PRIVATE -Wno-old-style-cast)

# Guest-side programs of the smoke test.
add_executable(vm-can-roundtrip guest/can_roundtrip.cpp)
rlg_project_options(vm-can-roundtrip)
target_compile_options(vm-can-roundtrip PRIVATE -Wno-old-style-cast)

add_executable(vm-gpio-edges guest/gpio_edges.cpp)
target_link_libraries(vm-gpio-edges PRIVATE PkgConfig::RLG_GPIOD1)
rlg_project_options(vm-gpio-edges)

add_executable(vm-spi-check guest/spi_check.cpp)
target_link_libraries(vm-spi-check PRIVATE rlg_vm_adc_model rlg_hal_replay PkgConfig::RLG_GPIOD1 fmt::fmt)
rlg_project_options(vm-spi-check)
target_compile_options(vm-spi-check PRIVATE -Wno-old-style-cast)

# The kernel cache survives the build tree when RLG_VM_CACHE names a folder
# (CI can point it at a persistent place); the default is under the build.
set(RLG_VM_CACHE "$ENV{RLG_VM_CACHE}" CACHE PATH "kernel cache of the VM tests (empty: <build>/vm-cache)")
if(RLG_VM_CACHE STREQUAL "")
  set(_vm_cache ${CMAKE_BINARY_DIR}/vm-cache)
else()
  set(_vm_cache ${RLG_VM_CACHE})
endif()
set_property(GLOBAL PROPERTY RLG_VM_CACHE_DIR ${_vm_cache})

# Fetches (or finds in the cache) the guest kernel and gpio-sim.ko once, for
# every VM test.
add_test(NAME vm_kernel COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/fetch-kernel.sh --cache ${_vm_cache})
set_tests_properties(vm_kernel PROPERTIES FIXTURES_SETUP vm_kernel LABELS vm TIMEOUT 600)

# A short simulator capture feeds the emulator (0.04 s at 2 MSPS).
set(_smoke ${CMAKE_CURRENT_BINARY_DIR}/smoke)
add_test(NAME vm_smoke_capture
         COMMAND rlg-sim --scenario paper --duration 0.04 --out ${_smoke}/capture --quiet)
set_tests_properties(vm_smoke_capture PROPERTIES FIXTURES_SETUP vm_smoke_capture LABELS vm)

rlg_add_vm_test(NAME vm_smoke PAYLOAD ${CMAKE_CURRENT_SOURCE_DIR}/smoke.sh
                BINS rlg-adc-emu vm-can-roundtrip vm-gpio-edges vm-spi-check
                FILES ${_smoke}/capture
                TIMEOUT 240 FIXTURES_REQUIRED vm_smoke_capture)

# The guest holds what it carries (issue 22): 180 MB of input, more than the debug preset's binaries make,
# unpacked whole and its sha256 checked in the guest (run-vm.sh sizes the guest's memory for the initramfs;
# at the 512 MB of before the payload fails: the file is not there).
set(_big ${CMAKE_CURRENT_BINARY_DIR}/large_initramfs/big)
add_test(NAME robust.vm_large_initramfs_input
         COMMAND sh -c "mkdir -p ${_big} && head -c 188743680 /dev/urandom > ${_big}/big.bin && cd ${_big} && sha256sum big.bin > big.sha256")
set_tests_properties(robust.vm_large_initramfs_input PROPERTIES FIXTURES_SETUP vm_large_initramfs LABELS vm)
rlg_add_vm_test(NAME robust.vm_guest_holds_a_large_initramfs PAYLOAD ${CMAKE_CURRENT_SOURCE_DIR}/large-initramfs.sh
                FILES ${_big} TIMEOUT 240 FIXTURES_REQUIRED vm_large_initramfs)

# The harness itself: a failing payload's status, files and console come out.
add_test(NAME vm_harness COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check-harness.sh ${_vm_cache}
         ${CMAKE_CURRENT_BINARY_DIR}/harness)
set_tests_properties(vm_harness PROPERTIES LABELS vm TIMEOUT 180 RESOURCE_LOCK rlg_vm FIXTURES_REQUIRED vm_kernel)
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/harness)
