ptzcal_add_library(ptzcal_calib_synthetic
  SRCS synthetic_scene.cpp
  DEPS ptzcal_calib_core)
