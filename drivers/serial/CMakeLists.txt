# The termios serial line shared by the Pelco-D and VISCA drivers, and the pty pair the simulated
# cameras run on. ptzcal_drivers_serial is the umbrella the CLI and the daemon link: the serial
# port, both codecs and drivers, VISCA over IP and the simulated cameras.
ptzcal_add_library(ptzcal_serial_port
  SRCS serial_io.cpp serial_port.cpp serial_options.cpp pty.cpp
  DEPS ptzcal_driver_common)

ptzcal_add_library(ptzcal_drivers_serial
  DEPS ptzcal_serial_port ptzcal_drivers_pelco_d ptzcal_drivers_visca ptzcal_drivers_sim)
