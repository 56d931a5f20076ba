# Programs a person runs.

# Outputs that appear whole or not at all (also the simulator's capture
# writer), and the standard streams and messages of every program.
add_library(rlg_output_file STATIC common/output_file.cpp common/standard_streams.cpp)
target_include_directories(rlg_output_file PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rlg_output_file PUBLIC fmt::fmt)
rlg_project_options(rlg_output_file)

# Host-side analysis shared by the programs (records files, calibration).
# Also what every program shares at start-up and on the way out: the command
# line's refusals, SIGINT / SIGTERM, the files of a run told apart.
add_library(rlg_host STATIC common/records.cpp common/calibration.cpp common/allan.cpp common/allan_report.cpp
            common/nnls.cpp common/pipeline_setup.cpp common/progress.cpp common/interrupt.cpp
            common/command_line.cpp common/run_files.cpp)
target_include_directories(rlg_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rlg_host PUBLIC Eigen3::Eigen rlg::firmware rlg_hal rlg_output_file CLI11::CLI11 fmt::fmt
                      PRIVATE nlohmann_json::nlohmann_json rlg_json_fields)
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
target_link_libraries(rlg-paper PRIVATE rlg::firmware rlg_hal_replay rlg_hal_sim rlg_hal_threaded rlg_host CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
rlg_project_options(rlg-paper)
target_compile_definitions(rlg-paper PRIVATE RLG_PYTHON="${RLG_PYTHON}"
                           RLG_PLOTS_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/python/rlg_plots.py")
install(TARGETS rlg-paper RUNTIME DESTINATION bin)
include(rlg-canlog/rlg-canlog.cmake)

# One sweep point in process (simulator -> firmware -> calibration -> Allan),
# for rlg-sweep: the shared core in common/experiment.cpp.
add_library(rlg_experiment STATIC common/experiment.cpp)
target_include_directories(rlg_experiment PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(rlg_experiment PUBLIC rlg_host rlg::firmware rlg::sim rlg_hal_sim PRIVATE fmt::fmt)
rlg_project_options(rlg_experiment)

# The version in rlg-sweep's resume key: a hash of every source that makes a
# point's numbers (cmake/SourceVersion.cmake), regenerated when one changes.
file(GLOB_RECURSE rlg_point_version_sources CONFIGURE_DEPENDS
     ${PROJECT_SOURCE_DIR}/firmware/include/*.hpp ${PROJECT_SOURCE_DIR}/firmware/src/*.cpp
     ${PROJECT_SOURCE_DIR}/firmware/src/*.hpp
     ${PROJECT_SOURCE_DIR}/sim/include/*.hpp ${PROJECT_SOURCE_DIR}/sim/src/*.cpp ${PROJECT_SOURCE_DIR}/sim/src/*.hpp
     ${PROJECT_SOURCE_DIR}/sim/scenarios/*.json
     ${PROJECT_SOURCE_DIR}/hal/include/*.hpp ${PROJECT_SOURCE_DIR}/hal/sim/*.hpp
     ${CMAKE_CURRENT_SOURCE_DIR}/common/*.hpp ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/rlg-point/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/rlg-point/*.hpp)
string(REPLACE ";" "\n" rlg_point_version_list "${rlg_point_version_sources}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/rlg_point_sources.txt.tmp "${rlg_point_version_list}\n")
file(COPY_FILE ${CMAKE_CURRENT_BINARY_DIR}/rlg_point_sources.txt.tmp ${CMAKE_CURRENT_BINARY_DIR}/rlg_point_sources.txt ONLY_IF_DIFFERENT)
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/rlg_point_version.hpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/rlg_point_version.hpp
          -DVERSION=${PROJECT_VERSION} -DROOT=${PROJECT_SOURCE_DIR} -DLIST=${CMAKE_CURRENT_BINARY_DIR}/rlg_point_sources.txt
          -P ${PROJECT_SOURCE_DIR}/cmake/SourceVersion.cmake
  DEPENDS ${rlg_point_version_sources} ${CMAKE_CURRENT_BINARY_DIR}/rlg_point_sources.txt ${PROJECT_SOURCE_DIR}/cmake/SourceVersion.cmake
  COMMENT "rlg-point: source version")
add_executable(rlg-point rlg-point/main.cpp ${CMAKE_CURRENT_BINARY_DIR}/generated/rlg_point_version.hpp)
target_include_directories(rlg-point PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(rlg-point PRIVATE rlg_experiment rlg_host rlg::sim CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
rlg_project_options(rlg-point)
install(TARGETS rlg-point RUNTIME DESTINATION bin)
