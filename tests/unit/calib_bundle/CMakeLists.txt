ptzcal_add_test(calib_bundle_test
  SRCS gradient_check_test.cpp rotating_bundle_test.cpp head_bundle_test.cpp parallax_test.cpp
  DEPS ptzcal_calib_bundle ptzcal_test_support)
# 200-run Monte-Carlo against the Cramer-Rao bound and Hartley Section 13 (~17 s in Release;
# minutes under the sanitizers on a loaded machine, hence the timeout).
ptzcal_add_test(calib_bundle_statistics_test
  SRCS statistics_test.cpp
  DEPS ptzcal_calib_bundle ptzcal_test_support
  LABELS slow
  TIMEOUT 300)
