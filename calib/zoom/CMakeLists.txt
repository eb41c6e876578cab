# Zoom model: intrinsics and distortion as monotone functions of the raw zoom position.
ptzcal_add_library(ptzcal_calib_zoom
  SRCS zoom_model.cpp
  DEPS ptzcal_calib_core)
