# The mock head's drive-train faults and the mock camera's lens and mounting.
ptzcal_add_test(drivers_mock_test
  SRCS mock_head_faults_test.cpp mock_camera_test.cpp
  DEPS ptzcal_drivers_mock ptzcal_calib_render ptzcal_test_support)
