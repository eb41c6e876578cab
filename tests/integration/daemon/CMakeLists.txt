# Integration tests that run the real ptzcald and ptzctl binaries.
add_library(ptzcal_daemon_fixture STATIC daemon_fixture.cpp)
target_include_directories(ptzcal_daemon_fixture PUBLIC ${PROJECT_SOURCE_DIR})
target_compile_definitions(ptzcal_daemon_fixture PRIVATE PTZCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
target_link_libraries(ptzcal_daemon_fixture PUBLIC nlohmann_json::nlohmann_json)
ptzcal_target_options(ptzcal_daemon_fixture)

ptzcal_add_test(daemon_protocol_test
  SRCS daemon_protocol_test.cpp
  DEPS ptzcal_daemon_fixture
  TIMEOUT 120)
add_dependencies(daemon_protocol_test ptzcald ptzctl)

ptzcal_add_test(daemon_monitor_test
  SRCS daemon_monitor_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_daemon_core
  TIMEOUT 120)
add_dependencies(daemon_monitor_test ptzcald)

# Whole recalibrations on the mock: tens of seconds, so not under the sanitizers (label slow).
ptzcal_add_test(daemon_recalibration_test
  SRCS daemon_recalibration_test.cpp
  DEPS ptzcal_daemon_fixture
  LABELS slow
  TIMEOUT 900)
add_dependencies(daemon_recalibration_test ptzcald)

# The SIGKILL series: minutes, so its own label, run by .ci/run.
ptzcal_add_test(daemon_fault_test
  SRCS daemon_fault_test.cpp
  DEPS ptzcal_daemon_fixture
  LABELS fault
  TIMEOUT 1800)
add_dependencies(daemon_fault_test ptzcald)

# The real daemon with the CAN and V4L2 system calls behind the fakes of tests/support.
add_executable(ptzcald_fakes ${PROJECT_SOURCE_DIR}/daemon/ptzcald/main.cpp ptzcald_fakes.cpp)
target_compile_definitions(ptzcald_fakes PRIVATE PTZCALD_NO_MAIN)
target_include_directories(ptzcald_fakes PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ptzcald_fakes PRIVATE ptzcal_daemon_server ptzcal_version ptzcal_test_support_can ptzcal_test_support_v4l2)
ptzcal_target_options(ptzcald_fakes)

# ptzcald started through its configuration file with every driver's documented [ptz] keys (the
# examples of docs/config.md), and with devices absent.
ptzcal_add_test(daemon_drivers_test
  SRCS daemon_drivers_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_drivers_sim ptzcal_onvif_sim
  TIMEOUT 180)
target_compile_definitions(daemon_drivers_test PRIVATE PTZCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(daemon_drivers_test ptzcald ptzcald_fakes)

# Lenses unlike the mock's default (a 30x zoom, 15 and 90 deg wide ends), the head's own geometry
# and pointing, through the real ptzcald: minutes each, so label slow (run by .ci/run).
ptzcal_add_test(daemon_lens_test
  SRCS daemon_lens_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_daemon_server
  LABELS slow
  TIMEOUT 1800)
add_dependencies(daemon_lens_test ptzcald)

# The 30x zoom at eight settings: about 9 minutes, more than CI's budget, so its own label, left
# out of the presets' test runs (`ctest --test-dir build/default -L long`, docs/contributing.md).
ptzcal_add_test(daemon_zoom_range_test
  SRCS daemon_zoom_range_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_daemon_server
  LABELS long
  TIMEOUT 2400)
add_dependencies(daemon_zoom_range_test ptzcald)

ptzcal_add_test(daemon_head_test
  SRCS daemon_head_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_daemon_server
  LABELS slow
  TIMEOUT 1800)
add_dependencies(daemon_head_test ptzcald)

# The metrics command, ptzctl metrics and the [telemetry] textfile on the real daemon.
ptzcal_add_test(daemon_metrics_integration_test
  SRCS daemon_metrics_test.cpp
  DEPS ptzcal_daemon_fixture
  LABELS integration
  TIMEOUT 120)
add_dependencies(daemon_metrics_integration_test ptzcald ptzctl)
find_program(PTZCAL_PROMTOOL promtool)
if(PTZCAL_PROMTOOL)
  target_compile_definitions(daemon_metrics_integration_test PRIVATE PTZCAL_PROMTOOL="${PTZCAL_PROMTOOL}")
endif()

# ptzcald without OpenCV and Ceres: its ELF NEEDED list, what an idle daemon maps, and a missing
# vision module reported by the job.
ptzcal_add_test(daemon_split_test
  SRCS daemon_split_test.cpp
  DEPS ptzcal_daemon_fixture
  TIMEOUT 120)
add_dependencies(daemon_split_test ptzcald ptzcal_vision ptzcal_mock_camera)
