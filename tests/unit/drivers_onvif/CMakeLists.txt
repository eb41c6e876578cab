# The onvif driver: its SOAP parsers (and their fuzz test), and the driver against the simulated
# ONVIF camera over HTTP on the loopback.
ptzcal_add_test(drivers_onvif_test
  SRCS onvif_driver_test.cpp onvif_soap_fuzz_test.cpp
  DEPS ptzcal_drivers_onvif ptzcal_drivers_registry ptzcal_onvif_sim)
add_dependencies(drivers_onvif_test ptzcal_onvif_module)
