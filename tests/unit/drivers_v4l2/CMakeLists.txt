ptzcal_add_test(drivers_v4l2_test
  SRCS pixel_format_test.cpp v4l2_capture_test.cpp uvc_ptz_test.cpp v4l2_loopback_test.cpp
  DEPS ptzcal_drivers_v4l2 ptzcal_test_support_v4l2 ptzcal_test_support)
