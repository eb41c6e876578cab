# Planar-target (Zhang) calibration with Ma, Chen & Moore's distortion models, and the reader of
# Zhang's point files. Ceres is public: planar_residual.h is the templated cost function.
ptzcal_add_library(ptzcal_calib_target
  SRCS point_file.cpp planar_calibration.cpp
  DEPS ptzcal_calib_core Eigen3::Eigen Ceres::ceres
  PRIVATE_DEPS ptzcal_calib_geometry)
