# SocketCAN port, CANopen master services and the CiA 402 two-axis pan-tilt driver.
ptzcal_add_library(ptzcal_drivers_can
  SRCS can_io.cpp can_port.cpp canopen.cpp cia402.cpp cia402_spec.cpp
  DEPS ptzcal_driver_common)
