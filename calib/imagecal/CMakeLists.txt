# Self-calibration from images: the front end, handing its matches to calib/selfcal; synthetic sets
# for the tests.
ptzcal_add_library(ptzcal_calib_imagecal
  SRCS image_selfcal.cpp synthetic_sets.cpp
  DEPS ptzcal_calib_vision ptzcal_calib_selfcal ptzcal_calib_io ptzcal_calib_bundle ptzcal_calib_core opencv_imgproc)
