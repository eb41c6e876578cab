# Camera model, rotation convention, errors and the distortion models (forward model templated in
# distortion.h, undistortion and the invertibility check in distortion_inverse.cpp). No Ceres, no
# OpenCV: every other calib library builds on this one.
ptzcal_add_library(ptzcal_calib_core
  SRCS distortion_inverse.cpp
  DEPS Eigen3::Eigen)
