ptzcal_add_test(drivers_can_test
  SRCS can_port_test.cpp canopen_test.cpp cia402_test.cpp
  DEPS ptzcal_drivers_can ptzcal_test_support_can ptzcal_test_support)
