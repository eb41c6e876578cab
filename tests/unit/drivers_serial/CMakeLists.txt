# Serial PTZ drivers: codecs (vectors of hardware-protocols.md), decoder fuzzing, the termios port
# on a real pty, and the Pelco-D / VISCA drivers against the simulated cameras.
ptzcal_add_test(drivers_serial_codec_test
  SRCS pelco_d_codec_test.cpp visca_codec_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_visca)

ptzcal_add_test(drivers_serial_fuzz_test
  SRCS decoder_fuzz_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_visca)

ptzcal_add_test(drivers_serial_port_test
  SRCS serial_port_test.cpp wire_log_test.cpp
  DEPS ptzcal_serial_port)

ptzcal_add_test(drivers_serial_pelco_d_driver_test
  SRCS pelco_d_driver_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_sim)

ptzcal_add_test(drivers_serial_visca_driver_test
  SRCS visca_driver_test.cpp
  DEPS ptzcal_drivers_visca ptzcal_drivers_sim)

ptzcal_add_test(drivers_serial_soft_limits_test
  SRCS soft_limits_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_sim)

# One test per transcript in tests/replay/serial (re-run cmake after adding one).
ptzcal_add_test(drivers_serial_replay_test
  SRCS replay_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_visca ptzcal_drivers_sim)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/replay/serial)

# Long timeouts on simulated time (FakeClock): no wall time.
ptzcal_add_test(drivers_serial_simulated_time_test
  SRCS simulated_time_test.cpp
  DEPS ptzcal_drivers_pelco_d ptzcal_drivers_visca ptzcal_serial_port)
