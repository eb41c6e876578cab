ptzcal_add_test(daemon_core_test
  SRCS protocol_test.cpp config_test.cpp mock_ptz_test.cpp calibration_record_test.cpp
  DEPS ptzcal_daemon_core ptzcal_daemon_config ptzcal_drivers_mock ptzcal_test_support)

# The configuration against the driver table: what --check-config refuses, the documentation's
# examples and tables, the example configuration of systemd/.
ptzcal_add_test(daemon_config_test
  SRCS config_drivers_test.cpp
  DEPS ptzcal_daemon_config ptzcal_daemon_server ptzcal_drivers_registry ptzcal_test_support)
target_compile_definitions(daemon_config_test PRIVATE PTZCAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
