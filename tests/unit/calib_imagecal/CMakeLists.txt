# The 10-set Monte-Carlo runs of the image self-calibration targets (rendering, SIFT and a bundle per set).
ptzcal_add_test(calib_imagecal_random_sets_test
  SRCS random_sets_test.cpp
  DEPS ptzcal_calib_imagecal ptzcal_test_support
  LABELS slow
  TIMEOUT 600)
# Zoom sequence, near-degenerate motion, textureless and non-overlapping frames (54 s measured
# on the loaded shared machine, the 15-frame zoom sequence most of it).
ptzcal_add_test(calib_imagecal_test
  SRCS image_selfcal_test.cpp
  DEPS ptzcal_calib_imagecal ptzcal_test_support
  LABELS slow
  TIMEOUT 300)
# Renders with parallax (camera centre off the rotation centre, a scene at 3-50 m), movers,
# exposure steps and a large flat sky; hardware angles in the image path. Four 9-frame solves
# and a fifth rendered set (64 s for the movers' set and 440 s for the angles' three solves on
# the shared machine at a load of 17; a fraction of that idle).
ptzcal_add_test(calib_imagecal_difficult_sets_test
  SRCS difficult_sets_test.cpp
  DEPS ptzcal_calib_imagecal ptzcal_test_support
  LABELS slow
  TIMEOUT 900)
