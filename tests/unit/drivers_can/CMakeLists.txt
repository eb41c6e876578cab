ptzcal_add_test(drivers_can_test
  SRCS can_port_test.cpp canopen_test.cpp cia402_test.cpp wire_log_test.cpp
  DEPS ptzcal_drivers_can ptzcal_test_support_can ptzcal_test_support)

# Long timeouts on simulated time (FakeClock): no wall time.
ptzcal_add_test(drivers_can_simulated_time_test
  SRCS simulated_time_test.cpp
  DEPS ptzcal_drivers_can ptzcal_test_support_can ptzcal_test_support)
