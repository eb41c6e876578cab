# Pelco-D: the pure codec and the driver (per-model tables, dead-man stop) on a SerialPort.
ptzcal_add_library(ptzcal_drivers_pelco_d
  SRCS pelco_d_codec.cpp pelco_d_driver.cpp pelco_d_spec.cpp
  DEPS ptzcal_driver_common ptzcal_serial_port Threads::Threads)
