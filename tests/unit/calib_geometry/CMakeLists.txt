ptzcal_add_test(calib_geometry_test
  SRCS homography_test.cpp chaining_test.cpp hartley_rotating_test.cpp hartley_weighted_test.cpp
       two_view_test.cpp
  DEPS ptzcal_calib_geometry ptzcal_calib_geometry_experiment ptzcal_calib_synthetic
       ptzcal_test_support)
