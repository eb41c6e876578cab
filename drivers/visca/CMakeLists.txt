# VISCA: the pure codec, the per-model tables, the serial and UDP (VISCA over IP) transports and
# the driver.
ptzcal_add_library(ptzcal_drivers_visca
  SRCS visca_codec.cpp visca_models.cpp visca_transport.cpp visca_driver.cpp visca_spec.cpp
  DEPS ptzcal_driver_common ptzcal_serial_port)
