# Kim-Hong pan-tilt self-calibration: the closed form (eqs 11-15), the "previous" varying-focal
# linear method (eqs 5-10), and the LM refinement on points and lines (Section 3, Ceres).
set(PTZCAL_PANTILT_SRCS pan_tilt_closed_form.cpp varying_focal_linear.cpp)
set(PTZCAL_PANTILT_DEPS ptzcal_calib_core Eigen3::Eigen Ceres::ceres)
# The point-based entry points need the DLT of calib/geometry (added before this folder).
if(TARGET ptzcal_calib_geometry)
  list(APPEND PTZCAL_PANTILT_SRCS pan_tilt_points.cpp pan_tilt_refine.cpp kim_hong_simulation.cpp)
  list(APPEND PTZCAL_PANTILT_DEPS ptzcal_calib_geometry)
endif()
ptzcal_add_library(ptzcal_calib_pantilt
  SRCS ${PTZCAL_PANTILT_SRCS}
  DEPS ${PTZCAL_PANTILT_DEPS})
