# HAL: interfaces (include/rlg/hal) and one folder per binding, each with the
# same file names for the same roles (adc_source, data_ready, can_port,
# clock) under include/rlg/hal/<binding>/, so every include names its binding:
# "rlg/hal/sim/adc_source.hpp", "rlg/hal/replay/adc_source.hpp",
# "rlg/hal/linux/adc_source.hpp".
add_library(rlg_hal INTERFACE)
target_include_directories(rlg_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
# ThreadedAdcSource (include/rlg/hal/threaded_adc_source.hpp): any source's reads in a producer thread.
find_package(Threads REQUIRED)
add_library(rlg_hal_threaded INTERFACE)
target_link_libraries(rlg_hal_threaded INTERFACE rlg_hal Threads::Threads)

# The ADC wire protocol shared by the board bindings (also in the cross build).
add_subdirectory(adc_wire)

add_library(rlg_hal_replay STATIC replay/capture_format.cpp replay/adc_source.cpp replay/stream_adc_source.cpp
            replay/wav_capture.cpp replay/npy_capture.cpp)
target_include_directories(rlg_hal_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/replay/include)
target_link_libraries(rlg_hal_replay PUBLIC rlg_hal nlohmann_json::nlohmann_json PRIVATE fmt::fmt rlg_json_fields)
rlg_project_options(rlg_hal_replay)

add_library(rlg_hal_sim INTERFACE)
target_include_directories(rlg_hal_sim INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/sim/include)
target_link_libraries(rlg_hal_sim INTERFACE rlg_hal rlg::sim)

# The Linux board binding (spidev, libgpiod, SocketCAN).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_subdirectory(linux)
endif()
