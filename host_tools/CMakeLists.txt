# Programs a person runs.

# Outputs that appear whole or not at all (also the simulator's capture writer).
add_library(rlg_output_file STATIC common/output_file.cpp)
target_include_directories(rlg_output_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rlg_output_file PRIVATE fmt::fmt)
rlg_project_options(rlg_output_file)

# Host-side analysis shared by the programs (records files, calibration).
add_library(rlg_host STATIC common/records.cpp common/calibration.cpp common/allan.cpp common/allan_report.cpp
            common/nnls.cpp common/pipeline_setup.cpp common/interrupt.cpp)
target_include_directories(rlg_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rlg_host PUBLIC Eigen3::Eigen rlg::firmware rlg_hal rlg_output_file
                      PRIVATE fmt::fmt nlohmann_json::nlohmann_json rlg_json_fields)
rlg_project_options(rlg_host)

# The Linux board daemon (returns by itself without libgpiod).
add_subdirectory(rlg-gyrod)

add_executable(rlg-sim rlg-sim/main.cpp)
target_link_libraries(rlg-sim PRIVATE rlg::sim rlg_host CLI11::CLI11 fmt::fmt)
rlg_project_options(rlg-sim)
install(TARGETS rlg-sim RUNTIME DESTINATION bin)

add_executable(rlg-run rlg-run/main.cpp)
target_link_libraries(rlg-run PRIVATE rlg::firmware rlg_hal_replay rlg_hal_sim rlg_host CLI11::CLI11 fmt::fmt)
rlg_project_options(rlg-run)
install(TARGETS rlg-run RUNTIME DESTINATION bin)

add_executable(rlg-calib rlg-calib/main.cpp)
target_link_libraries(rlg-calib PRIVATE rlg_host CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
rlg_project_options(rlg-calib)
install(TARGETS rlg-calib RUNTIME DESTINATION bin)

add_executable(rlg-allan rlg-allan/main.cpp)
target_link_libraries(rlg-allan PRIVATE rlg_host CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
rlg_project_options(rlg-allan)
install(TARGETS rlg-allan RUNTIME DESTINATION bin)

add_executable(rlg-paper rlg-paper/main.cpp)
target_link_libraries(rlg-paper PRIVATE rlg::firmware rlg_hal_replay rlg_hal_sim rlg_host CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
rlg_project_options(rlg-paper)
target_compile_definitions(rlg-paper PRIVATE RLG_PYTHON="${RLG_PYTHON}"
                           RLG_PLOTS_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/python/rlg_plots.py")
install(TARGETS rlg-paper RUNTIME DESTINATION bin)
include(rlg-canlog/rlg-canlog.cmake)
