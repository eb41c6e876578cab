ptzcal_add_test(calib_core_test
  SRCS rotation_test.cpp
  DEPS ptzcal_calib_core ptzcal_calib_synthetic ptzcal_test_support)
