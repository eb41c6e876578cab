# FakeV4l2Io: the V4L2 device fake behind drivers/v4l2/v4l2_io.h (libjpeg, no OpenCV: the
# benchmark links it into ptzcald to measure the real-driver footprint).
ptzcal_add_library(ptzcal_test_support_v4l2
  SRCS fake_v4l2_io.cpp
  DEPS ptzcal_drivers_v4l2 JPEG::JPEG)
