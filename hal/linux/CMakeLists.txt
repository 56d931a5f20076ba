# Linux board binding (issue 5): the spidev ADC source of
# hal/adc-wire-protocol.md, its data-ready line through libgpiod, and the
# SocketCAN link of the CAN node.
#
#   rlg_hal_linux         the binding without a GPIO backend: ADC source (the
#                         frame codec is hal/adc_wire's rlg_hal_adc_wire, shared
#                         with hal/stm32h7), DRDY logic, spidev, CAN link, SocketCAN
#   rlg_hal_linux_gpiod1  + the libgpiod 1.x backend (Debian 12: libgpiod-dev 1.6)
#   rlg_hal_linux_gpiod2  + the libgpiod 2.x backend: the system's when it is
#                         2.x, else bookworm-backports' 2.1 fetched by
#                         cmake/fetch-libgpiod-v2.sh and linked statically
#   rlg_hal_linux_gpiod   the system libgpiod's variant (what rlg-gyrod uses)
#
# A program links one variant: both libraries define the same gpiod_* C
# symbols. The global property RLG_GPIOD_VARIANTS lists those built (1, 2).
find_package(PkgConfig REQUIRED)

add_library(rlg_hal_linux STATIC
  adc_source.cpp
  clock.cpp
  data_ready.cpp
  spidev_bus.cpp
  can_link.cpp
  realtime.cpp
  socketcan.cpp)
target_include_directories(rlg_hal_linux PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(rlg_hal_linux PUBLIC rlg_hal rlg_hal_adc_wire rlg::firmware)
rlg_project_options(rlg_hal_linux)

option(RLG_GPIOD_STATIC "Link libgpiod statically, so rlg-gyrod runs where libgpiod is not installed" ON)
option(RLG_FETCH_LIBGPIOD_V2 "When the system libgpiod is 1.x, fetch 2.x from bookworm-backports (private apt configuration) to build and test the v2 backend too" ON)

# rlg_gpiod_variant(<major> <include dirs> <library>)
function(rlg_gpiod_variant major includes library version)
  set(t rlg_hal_linux_gpiod${major})
  add_library(${t} STATIC gpiod_v${major}.cpp)
  target_include_directories(${t} SYSTEM PRIVATE ${includes})
  target_link_libraries(${t} PUBLIC rlg_hal_linux ${library})
  target_compile_definitions(${t} INTERFACE RLG_GPIOD_API=${major} RLG_GPIOD_VERSION="${version}")
  rlg_project_options(${t})
  set_property(GLOBAL APPEND PROPERTY RLG_GPIOD_VARIANTS ${major})
  message(STATUS "hal/linux: libgpiod ${version} (v${major} API) -> ${t} (${library})")
endfunction()

# The system's libgpiod, through pkg-config.
pkg_check_modules(RLG_GPIOD_SYS QUIET libgpiod)
set(system_major 0)
if(RLG_GPIOD_SYS_FOUND)
  string(REGEX MATCH "^[0-9]+" system_major "${RLG_GPIOD_SYS_VERSION}")
  set(lib "${RLG_GPIOD_SYS_LINK_LIBRARIES}")
  if(RLG_GPIOD_STATIC)
    find_library(RLG_GPIOD_SYS_STATIC NAMES libgpiod.a HINTS ${RLG_GPIOD_SYS_LIBDIR} ${RLG_GPIOD_SYS_LIBRARY_DIRS} NO_DEFAULT_PATH)
    if(RLG_GPIOD_SYS_STATIC)
      set(lib "${RLG_GPIOD_SYS_STATIC}")
    endif()
  endif()
  if(system_major GREATER_EQUAL 2)
    rlg_gpiod_variant(2 "${RLG_GPIOD_SYS_INCLUDE_DIRS}" "${lib}" "${RLG_GPIOD_SYS_VERSION}")
  else()
    rlg_gpiod_variant(1 "${RLG_GPIOD_SYS_INCLUDE_DIRS}" "${lib}" "${RLG_GPIOD_SYS_VERSION}")
  endif()
else()
  message(WARNING "hal/linux: no libgpiod found by pkg-config (Debian: apt-get install libgpiod-dev pkg-config): "
                  "the data-ready backends and rlg-gyrod are not built")
endif()

# libgpiod 2.x beside a 1.x system, so that both backends are built and tested.
if(system_major EQUAL 1 AND RLG_FETCH_LIBGPIOD_V2)
  set(cache ${CMAKE_BINARY_DIR}/_deps/libgpiod-v2)
  execute_process(COMMAND sh ${CMAKE_CURRENT_LIST_DIR}/../../cmake/fetch-libgpiod-v2.sh ${cache}
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_STRIP_TRAILING_WHITESPACE)
  if(rc EQUAL 0)
    if(out)
      message(STATUS "${out}")
    endif()
    set(saved "$ENV{PKG_CONFIG_PATH}")
    set(ENV{PKG_CONFIG_PATH} "${cache}/pkgconfig")
    pkg_check_modules(RLG_GPIOD_V2 QUIET libgpiod>=2)
    set(ENV{PKG_CONFIG_PATH} "${saved}")
    if(RLG_GPIOD_V2_FOUND)
      rlg_gpiod_variant(2 "${RLG_GPIOD_V2_INCLUDE_DIRS}" "${RLG_GPIOD_V2_LINK_LIBRARIES}" "${RLG_GPIOD_V2_VERSION}")
    else()
      message(WARNING "hal/linux: ${cache}/pkgconfig/libgpiod.pc is not a libgpiod 2.x: v2 backend not built")
    endif()
  elseif(DEFINED ENV{CI})
    # CI tests both backends, never silently one.
    message(FATAL_ERROR "hal/linux: libgpiod 2.x could not be fetched from bookworm-backports: ${err}")
  else()
    message(WARNING "hal/linux: libgpiod 2.x could not be fetched (${err}); only the v1 backend is built "
                    "(-DRLG_FETCH_LIBGPIOD_V2=OFF silences this)")
  endif()
endif()

if(system_major GREATER_EQUAL 2)
  add_library(rlg_hal_linux_gpiod ALIAS rlg_hal_linux_gpiod2)
elseif(system_major EQUAL 1)
  add_library(rlg_hal_linux_gpiod ALIAS rlg_hal_linux_gpiod1)
endif()
