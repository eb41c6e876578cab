ptzcal_add_test(calib_zoom_test
  SRCS zoom_model_test.cpp
  DEPS ptzcal_calib_zoom)
