# The rtsp frame source (and its GStreamer module) against the simulated camera's RTSP server on
# loopback: frames, freshness, reconnection, errors. A few seconds each (real sockets, real time).
ptzcal_add_test(drivers_rtsp_test
  SRCS rtsp_frame_source_test.cpp
  DEPS ptzcal_drivers_rtsp ptzcal_drivers_registry ptzcal_tools_rtsp_sim opencv_imgproc opencv_imgcodecs
  LABELS integration
  TIMEOUT 120)
