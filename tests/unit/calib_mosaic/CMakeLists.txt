ptzcal_add_test(calib_mosaic_test
  SRCS mosaic_test.cpp
  DEPS ptzcal_calib_mosaic ptzcal_calib_imagecal opencv_imgcodecs ptzcal_test_support)
