# The `rtsp` frame source: the part every program links (the table entry and the FrameSource,
# which loads the GStreamer half on Open) and the GStreamer half itself, a module installed beside
# ptzcal's other modules and loaded with dlopen (base/module_loader.h) only when configured.
pkg_check_modules(GSTREAMER REQUIRED IMPORTED_TARGET GLOBAL gstreamer-1.0 gstreamer-app-1.0 gstreamer-video-1.0)

ptzcal_add_library(ptzcal_drivers_rtsp
  SRCS rtsp_frame_source.cpp rtsp_spec.cpp
  DEPS ptzcal_driver_common
  PRIVATE_DEPS ptzcal_base_module_loader)

add_library(ptzcal_rtsp_module MODULE rtsp_stream_gst.cpp)
ptzcal_target_layer_includes(ptzcal_rtsp_module PRIVATE)
ptzcal_target_options(ptzcal_rtsp_module)
target_link_libraries(ptzcal_rtsp_module PRIVATE PkgConfig::GSTREAMER)
set_target_properties(ptzcal_rtsp_module PROPERTIES
  OUTPUT_NAME ptzcal_rtsp PREFIX "" SUFFIX ".so"
  LIBRARY_OUTPUT_DIRECTORY ${PTZCAL_MODULE_BUILD_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_link_options(ptzcal_rtsp_module PRIVATE -Wl,--no-undefined)
install(TARGETS ptzcal_rtsp_module LIBRARY DESTINATION ${PTZCAL_MODULE_DIR} COMPONENT runtime)
add_dependencies(ptzcal_drivers_rtsp ptzcal_rtsp_module)  # who links the source can load its module
