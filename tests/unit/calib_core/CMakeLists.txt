ptzcal_add_test(calib_core_test
  SRCS rotation_test.cpp
  DEPS ptzcal_calib_core ptzcal_calib_synthetic ptzcal_test_support)

# The distortion tests instantiate the forward model with ceres::Jet, hence Ceres here (the core
# library itself stays free of it).
ptzcal_add_test(calib_core_distortion_test
  SRCS distortion_test.cpp
  DEPS ptzcal_calib_core ptzcal_test_support Ceres::ceres)
