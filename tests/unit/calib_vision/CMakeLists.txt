# The image front end: renderer geometry, features, robust homographies, lines.
ptzcal_add_test(calib_vision_renderer_test
  SRCS renderer_test.cpp undistort_test.cpp procedural_sky_test.cpp render_math_test.cpp
  DEPS ptzcal_calib_vision ptzcal_test_support)
ptzcal_add_test(calib_vision_features_test
  SRCS features_test.cpp
  DEPS ptzcal_calib_vision ptzcal_test_support)
ptzcal_add_test(calib_vision_homography_test
  SRCS robust_homography_test.cpp
  DEPS ptzcal_calib_vision ptzcal_test_support)
ptzcal_add_test(calib_vision_lines_test
  SRCS line_features_test.cpp
  DEPS ptzcal_calib_vision ptzcal_test_support)
ptzcal_add_test(calib_vision_patch_alignment_test
  SRCS patch_alignment_test.cpp
  DEPS ptzcal_calib_vision ptzcal_test_support)
