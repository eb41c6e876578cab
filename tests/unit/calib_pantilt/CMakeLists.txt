ptzcal_add_test(calib_pantilt_closed_form_test
  SRCS closed_form_test.cpp points_test.cpp
  DEPS ptzcal_calib_pantilt ptzcal_calib_synthetic ptzcal_test_support)
ptzcal_add_test(calib_pantilt_refine_test
  SRCS refine_test.cpp
  DEPS ptzcal_calib_pantilt ptzcal_test_support)
ptzcal_add_test(calib_pantilt_protocol_test
  SRCS kim_hong_protocol_test.cpp
  DEPS ptzcal_calib_pantilt ptzcal_test_support)
# 200-trial statistics at 8 angles: tens of seconds in Release.
ptzcal_add_test(calib_pantilt_refine_protocol_test
  SRCS kim_hong_refine_protocol_test.cpp
  DEPS ptzcal_calib_pantilt ptzcal_test_support
  LABELS slow TIMEOUT 600)
