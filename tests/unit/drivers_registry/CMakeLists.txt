# The driver table: declarations, option validation, makers.
ptzcal_add_test(drivers_registry_test
  SRCS registry_test.cpp
  DEPS ptzcal_drivers_registry)
