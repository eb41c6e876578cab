# The pan-tilt head's geometry (theodolite terms), its Ceres cost pieces, and pointing.
ptzcal_add_library(ptzcal_calib_head
  SRCS head_model.cpp
  DEPS ptzcal_calib_core Ceres::ceres)
