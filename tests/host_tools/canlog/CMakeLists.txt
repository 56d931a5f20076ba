# rlg-canlog: the candump reader, the decoder and the command client (unit
# tests on a real firmware run), and the program end to end on candump logs
# made from a firmware run. Added from tests/CMakeLists.txt with
# add_subdirectory(host_tools/canlog). Paths are relative to
# CMAKE_CURRENT_LIST_DIR so the file also works when include()d.
set(_dir ${CMAKE_CURRENT_LIST_DIR})
set(_out ${CMAKE_CURRENT_BINARY_DIR}/canlog)

add_executable(test_candump ${_dir}/test_candump.cpp)
target_link_libraries(test_candump PRIVATE rlg_canlog GTest::gtest_main)
rlg_project_options(test_candump)
target_compile_options(test_candump PRIVATE -Wno-conversion -Wno-old-style-cast)
gtest_discover_tests(test_candump DISCOVERY_TIMEOUT 60)

add_executable(test_canlog ${_dir}/test_canlog.cpp)
target_include_directories(test_canlog PRIVATE ${_dir} ${PROJECT_SOURCE_DIR}/tests/firmware)
target_link_libraries(test_canlog PRIVATE rlg_canlog rlg_host rlg::sim rlg_hal_sim GTest::gtest_main)
rlg_project_options(test_canlog)
target_compile_options(test_canlog PRIVATE -Wno-conversion -Wno-double-promotion -Wno-old-style-cast)
gtest_discover_tests(test_canlog DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

add_executable(make_canlog_fixture ${_dir}/make_canlog_fixture.cpp)
target_include_directories(make_canlog_fixture PRIVATE ${_dir} ${PROJECT_SOURCE_DIR}/tests/firmware)
target_link_libraries(make_canlog_fixture PRIVATE rlg_canlog rlg_host rlg::sim rlg_hal_sim nlohmann_json::nlohmann_json)
rlg_project_options(make_canlog_fixture)
target_compile_options(make_canlog_fixture PRIVATE -Wno-conversion -Wno-double-promotion)

# The logs, from a real firmware run.
add_test(NAME rlg_canlog.fixture COMMAND make_canlog_fixture ${_out})
set_tests_properties(rlg_canlog.fixture PROPERTIES FIXTURES_SETUP canlog_logs)

# A log decodes to the records the firmware made, line for line (classic and FD).
foreach(kind classic fd)
  add_test(NAME rlg_canlog.${kind}_log_to_csv
           COMMAND rlg-canlog --log ${_out}/${kind}.log -o ${_out}/${kind}.csv --candump-out ${_out}/${kind}_copy.log
                   --summary ${_out}/${kind}_summary.json)
  set_tests_properties(rlg_canlog.${kind}_log_to_csv PROPERTIES FIXTURES_REQUIRED canlog_logs
    FIXTURES_SETUP canlog_${kind}_csv
    PASS_REGULAR_EXPRESSION "[0-9]+ records written to [^\n]*\n.*sequence gaps: 0 \\(0 records missing, 0 of them dropped by the gyro's queue and flagged\\)\n  CRC errors: 0 in record frames, 0 in other frames; incomplete records: 0; wrong lengths: 0")
  add_test(NAME rlg_canlog.${kind}_csv_equals_the_firmware_records
           COMMAND ${CMAKE_COMMAND} -DGOT=${_out}/${kind}.csv -DWANT=${_out}/${kind}_expected.csv -P ${_dir}/compare_records.cmake)
  set_tests_properties(rlg_canlog.${kind}_csv_equals_the_firmware_records PROPERTIES FIXTURES_REQUIRED canlog_${kind}_csv
    PASS_REGULAR_EXPRESSION "records identical: [0-9][0-9][0-9]+ lines")
endforeach()

# rlg-calib and rlg-allan take rlg-canlog's CSV as they take rlg-run's.
add_test(NAME rlg_canlog.csv_feeds_rlg_calib COMMAND rlg-calib ${_out}/classic.csv --min-span 2 -o ${_out}/calibration.json)
set_tests_properties(rlg_canlog.csv_feeds_rlg_calib PROPERTIES FIXTURES_REQUIRED canlog_classic_csv
  PASS_REGULAR_EXPRESSION "rlg-calib: 2[0-9][0-9] records over 3 s .*\n  a = [-0-9.e]+ \\+- [0-9.e-]+, b = ")
add_test(NAME rlg_canlog.csv_feeds_rlg_allan
         COMMAND rlg-allan ${_out}/classic.csv --arcsec-per-count 0.60555 -o ${_out}/allan.json)
set_tests_properties(rlg_canlog.csv_feeds_rlg_allan PROPERTIES FIXTURES_REQUIRED canlog_classic_csv
  PASS_REGULAR_EXPRESSION "X: overlapping Allan deviation \\(deg/h\\)")

# Lost records and corrupt frames are reported with their exact counts.
add_test(NAME rlg_canlog.damaged_log_reports_gaps_and_crc_errors
         COMMAND rlg-canlog --log ${_out}/damaged.log -o ${_out}/damaged.csv --summary ${_out}/damaged_summary.json)
set_tests_properties(rlg_canlog.damaged_log_reports_gaps_and_crc_errors PROPERTIES FIXTURES_REQUIRED canlog_logs
  PASS_REGULAR_EXPRESSION "sequence gaps: 4 \\(6 records missing, 0 of them dropped by the gyro's queue and flagged\\): 20\\.\\.22, 100\\.\\.100, 150\\.\\.150, 200\\.\\.200\n  CRC errors: 2 in record frames, 1 in other frames; incomplete records: 2; wrong lengths: 0")

# Records of a protocol version this rlg-canlog does not read are refused (not decoded as version 2's),
# counted and named, exit 2; the records of version 2 before them are written.
add_test(NAME rlg_canlog.unknown_protocol_version_is_refused COMMAND sh -c
         "$<TARGET_FILE:rlg-canlog> --log ${_out}/version3.log -o ${_out}/version3.csv; echo exit=$?; grep -vc '^#' ${_out}/version3.csv")
set_tests_properties(rlg_canlog.unknown_protocol_version_is_refused PROPERTIES FIXTURES_REQUIRED canlog_logs
  PASS_REGULAR_EXPRESSION "rlg-canlog: [0-9]+ records of protocol version 3 refused: this rlg-canlog reads protocol version 2 only \\(firmware/can-protocol\\.md\\); they are not in the records\n.*exit=2\n201\n$")
add_test(NAME rlg_canlog.protocol_version_1_log_is_refused COMMAND sh -c
         "$<TARGET_FILE:rlg-canlog> --log ${_out}/version1.log -o ${_out}/version1.csv; echo exit=$?; grep -vc '^#' ${_out}/version1.csv")
set_tests_properties(rlg_canlog.protocol_version_1_log_is_refused PROPERTIES FIXTURES_REQUIRED canlog_logs
  PASS_REGULAR_EXPRESSION "rlg-canlog: 2[0-9][0-9] records of protocol version 1 \\(no RLG_RECORD_SEQUENCE frame, or a 48-byte FD frame\\) refused: this rlg-canlog reads protocol version 2 only[^\n]*\n.*exit=2\n1\n$")

# Bad input: a malformed line is counted, listed with its line and column, and skipped (the six good
# lines before it are read); wrong options say what is wrong.
add_test(NAME rlg_canlog.malformed_log_names_file_and_line COMMAND rlg-canlog --log ${_out}/malformed.log -o ${_out}/malformed.csv)
set_tests_properties(rlg_canlog.malformed_log_names_file_and_line PROPERTIES FIXTURES_REQUIRED canlog_logs
  PASS_REGULAR_EXPRESSION "frames: 6 over .*malformed lines skipped: 1\n    line 7: 'G' at column 28 is not a hex digit of the identifier")
add_test(NAME rlg_canlog.missing_log COMMAND rlg-canlog --log ${_out}/no_such.log -o ${_out}/none.csv)
set_tests_properties(rlg_canlog.missing_log PROPERTIES PASS_REGULAR_EXPRESSION "no_such\\.log: cannot open the candump log")
add_test(NAME rlg_canlog.interface_without_socketcan_says_why COMMAND rlg-canlog -i rlgnone0 -d 1)
set_tests_properties(rlg_canlog.interface_without_socketcan_says_why PROPERTIES
  PASS_REGULAR_EXPRESSION "EAFNOSUPPORT[^\n]*this kernel has no SocketCAN|there is no network interface \"rlgnone0\"")
add_test(NAME rlg_canlog.commands_need_an_interface COMMAND rlg-canlog --log ${_out}/classic.log --reset)
set_tests_properties(rlg_canlog.commands_need_an_interface PROPERTIES
  PASS_REGULAR_EXPRESSION "commands need a live interface \\(-i\\): a log file cannot answer them")
add_test(NAME rlg_canlog.bad_calibration_window COMMAND rlg-canlog -i rlgnone0 --start-calibration 1,4)
set_tests_properties(rlg_canlog.bad_calibration_window PROPERTIES
  PASS_REGULAR_EXPRESSION "--start-calibration: records per sub-window \"1\" must be 2\\.\\.65535")
add_test(NAME rlg_canlog.bad_calibration_file COMMAND rlg-canlog -i rlgnone0 --set-calibration ${_dir}/CMakeLists.txt)
set_tests_properties(rlg_canlog.bad_calibration_file PROPERTIES PASS_REGULAR_EXPRESSION "bad calibration: [^\n]*CMakeLists\\.txt: not JSON")

# Other tools read our logs: python-can's CanutilsLogReader (and can-utils'
# log2asc when installed), on the firmware's logs and on rlg-canlog's copies.
if(EXISTS "${RLG_PYTHON}")
  execute_process(COMMAND ${RLG_PYTHON} -c "import can" RESULT_VARIABLE _no_python_can OUTPUT_QUIET ERROR_QUIET)
  if(_no_python_can EQUAL 0)
    find_program(RLG_LOG2ASC log2asc)
    set(_log2asc "")
    if(RLG_LOG2ASC)
      set(_log2asc ${RLG_LOG2ASC})
    endif()
    add_test(NAME rlg_canlog.python_can_reads_our_logs
             COMMAND ${RLG_PYTHON} ${_dir}/test_python_can.py ${_out}/frames.json ${_out} ${_log2asc})
    set_tests_properties(rlg_canlog.python_can_reads_our_logs PROPERTIES
      FIXTURES_REQUIRED "canlog_logs;canlog_classic_csv;canlog_fd_csv"
      PASS_REGULAR_EXPRESSION "\n[46] passed, 0 failed")
  else()
    message(WARNING "${RLG_PYTHON} has no python-can: the python-can log-reading test is not run")
  endif()
endif()
