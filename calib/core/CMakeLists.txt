# Camera model, rotation convention, errors and the distortion models.
ptzcal_add_library(ptzcal_calib_core
  DEPS Eigen3::Eigen)
