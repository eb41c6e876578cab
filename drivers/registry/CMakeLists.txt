# The driver table: every PTZ driver and frame source, declared beside its code and listed once
# here, with the validation and the makers the daemon and `ptzcal ptz` share.
ptzcal_add_library(ptzcal_drivers_registry
  SRCS registry.cpp
  DEPS ptzcal_driver_common ptzcal_drivers_mock ptzcal_drivers_serial ptzcal_drivers_sim ptzcal_drivers_v4l2
       ptzcal_drivers_can ptzcal_drivers_onvif_spec ptzcal_drivers_rtsp)
add_dependencies(ptzcal_drivers_registry ptzcal_onvif_module)  # what make()s an onvif driver loads it
