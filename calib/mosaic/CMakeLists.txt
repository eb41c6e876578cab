# Mosaic of calibrated frames (reference frame, cylindrical or spherical panorama).
ptzcal_add_library(ptzcal_calib_mosaic
  SRCS mosaic.cpp
  DEPS ptzcal_calib_core opencv_imgproc opencv_core)
