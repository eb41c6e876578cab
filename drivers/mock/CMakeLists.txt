# The mock PTZ head and the synthetic frame source that renders what it points at (the only driver
# that uses the calibration library: its renderer).
ptzcal_add_library(ptzcal_drivers_mock
  SRCS mock_ptz.cpp synthetic_frame_source.cpp mock_spec.cpp
  DEPS ptzcal_driver_common ptzcal_calib_core
  PRIVATE_DEPS ptzcal_calib_render)
