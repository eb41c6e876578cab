# The head's geometry and pointing.
ptzcal_add_test(calib_head_test
  SRCS pointing_test.cpp
  DEPS ptzcal_calib_head)
