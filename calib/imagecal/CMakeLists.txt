# Self-calibration from images: front end, closed-form start, bundle; synthetic sets for the tests.
ptzcal_add_library(ptzcal_calib_imagecal
  SRCS image_selfcal.cpp synthetic_sets.cpp
  DEPS ptzcal_calib_vision ptzcal_calib_bundle ptzcal_calib_pantilt ptzcal_calib_core opencv_imgproc)

