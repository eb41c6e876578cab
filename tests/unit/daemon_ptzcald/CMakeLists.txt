ptzcal_add_test(daemon_ptzcald_test
  SRCS head_motion_test.cpp zoom_bootstrap_test.cpp pointing_test.cpp
  DEPS ptzcal_daemon_server ptzcal_calib_vision ptzcal_drivers_mock)
