# The Prometheus text writer of ptzcald's metrics, read back with a parser written from the
# format's specification (tests/support/prometheus_text.h); promtool checks it too when installed.
ptzcal_add_test(daemon_metrics_test
  SRCS metrics_test.cpp
  DEPS ptzcal_daemon_metrics ptzcal_test_support)
find_program(PTZCAL_PROMTOOL promtool)
if(PTZCAL_PROMTOOL)
  target_compile_definitions(daemon_metrics_test PRIVATE PTZCAL_PROMTOOL="${PTZCAL_PROMTOOL}")
endif()
