# Homographies (DLT from points and lines, transfer errors, Hartley 5.1-5.2 chaining) and
# Hartley's closed-form self-calibration (Section 6 constant K, Section 11 two views).
ptzcal_add_library(ptzcal_calib_geometry
  SRCS homography.cpp chaining.cpp hartley_rotating.cpp two_view.cpp
  DEPS ptzcal_calib_core Eigen3::Eigen)
# The synthetic protocols of Hartley Sections 10.1 and 13.1, shared by tests and bench.
ptzcal_add_library(ptzcal_calib_geometry_experiment
  NO_INSTALL
  SRCS hartley_experiment.cpp
  DEPS ptzcal_calib_geometry ptzcal_calib_synthetic)
