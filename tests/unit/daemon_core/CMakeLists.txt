ptzcal_add_test(daemon_core_test
  SRCS protocol_test.cpp config_test.cpp mock_ptz_test.cpp calibration_record_test.cpp
  DEPS ptzcal_daemon_core ptzcal_drivers_mock ptzcal_test_support)
