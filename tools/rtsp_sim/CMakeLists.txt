# The simulated IP camera's RTSP server (gst-rtsp-server), rendering a simulated head's view with
# the synthetic frame source. Serves the tests of the rtsp frame source and `ptzcal sim-ip`; not
# part of the installed library.
pkg_check_modules(GST_RTSP_SERVER REQUIRED IMPORTED_TARGET gstreamer-rtsp-server-1.0 gstreamer-app-1.0)
ptzcal_add_library(ptzcal_tools_rtsp_sim
  SRCS rtsp_sim_server.cpp
  DEPS ptzcal_driver_common ptzcal_drivers_mock opencv_core
  PRIVATE_DEPS PkgConfig::GST_RTSP_SERVER)
