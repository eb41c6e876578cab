# Rotating-camera bundle adjustment (Hartley Section 8, generalised) with distortion, angle priors
# and uncertainty.
ptzcal_add_library(ptzcal_calib_bundle
  SRCS rotating_bundle.cpp bundle_scenes.cpp head_estimation.cpp head_scenes.cpp
  DEPS ptzcal_calib_core ptzcal_calib_head Ceres::ceres)
