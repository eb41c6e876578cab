# The mock PTZ head and the synthetic frame source that renders what it points at (the only driver
# that uses the calibration library: its renderer). The renderer itself, and OpenCV with it, is the
# module ptzcal_mock_camera.so (mock_renderer.h), loaded at the first grab.
ptzcal_add_library(ptzcal_drivers_mock
  SRCS mock_ptz.cpp synthetic_frame_source.cpp mock_spec.cpp
  DEPS ptzcal_driver_common ptzcal_calib_core ptzcal_base_module_loader)
ptzcal_add_module(ptzcal_mock_camera
  SRCS mock_renderer_module.cpp
  DEPS ptzcal_calib_render ptzcal_driver_common)
add_dependencies(ptzcal_drivers_mock ptzcal_mock_camera)
