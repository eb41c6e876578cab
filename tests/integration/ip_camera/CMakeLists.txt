# The IP camera path end to end: the real ptzcald with the onvif driver and rtsp frames against
# `ptzcal sim-ip` (a simulated camera in a process of its own); and GStreamer loaded only when
# the frames come over RTSP.
ptzcal_add_test(ip_camera_test
  SRCS ip_camera_test.cpp
  DEPS ptzcal_daemon_fixture ptzcal_onvif_sim ptzcal_tools_rtsp_sim
  LABELS integration
  TIMEOUT 300)
add_dependencies(ip_camera_test ptzcald ptzcal)
