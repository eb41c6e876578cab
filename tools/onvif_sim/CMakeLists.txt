# The simulated ONVIF IP camera (HTTP side): a simulated head shared with the RTSP side of
# `ptzcal sim-ip`, and the device, media and PTZ services on libmicrohttpd, which check every
# request they get. For the onvif driver's tests, `ptzcal sim-ip` and bring-up without a camera.
ptzcal_add_library(ptzcal_onvif_sim
  SRCS simulated_head.cpp onvif_sim_server.cpp
  DEPS ptzcal_drivers_sim ptzcal_driver_common
  PRIVATE_DEPS PkgConfig::MICROHTTPD pugixml::pugixml OpenSSL::Crypto Threads::Threads)
