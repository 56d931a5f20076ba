# HAL: interfaces (include/rlg/hal) and one folder per binding.
add_library(rlg_hal INTERFACE)
target_include_directories(rlg_hal INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)

# The ADC wire protocol shared by the board bindings (also in the cross build).
add_subdirectory(adc_wire)

add_library(rlg_hal_replay STATIC replay/capture_format.cpp replay/replay_adc_source.cpp)
target_include_directories(rlg_hal_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/replay)
target_link_libraries(rlg_hal_replay PUBLIC rlg_hal nlohmann_json::nlohmann_json PRIVATE fmt::fmt rlg_json_fields)
rlg_project_options(rlg_hal_replay)

add_library(rlg_hal_sim INTERFACE)
target_include_directories(rlg_hal_sim INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/sim)
target_link_libraries(rlg_hal_sim INTERFACE rlg_hal rlg::sim)

# The Linux board binding (spidev, libgpiod, SocketCAN).
if(CMAKE_SYSTEM_NAME STREQUAL "Linux")
  add_subdirectory(linux)
endif()
