# V4L2 capture (FrameSource) and the UVC PTZ driver (drivers/uvc/), which shares the V4L2 syscall
# interface; one library so the CLI and daemon link one name.
ptzcal_add_library(ptzcal_drivers_v4l2
  SRCS v4l2_io.cpp pixel_format.cpp v4l2_capture.cpp ${CMAKE_CURRENT_SOURCE_DIR}/../uvc/uvc_ptz.cpp
       ${CMAKE_CURRENT_SOURCE_DIR}/../uvc/uvc_spec.cpp
  DEPS ptzcal_driver_common
  PRIVATE_DEPS JPEG::JPEG)
