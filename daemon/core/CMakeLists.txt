# What ptzcald and ptzctl share: the protocol codec, the calibration record (and the base logger).
ptzcal_add_library(ptzcal_daemon_core
  SRCS protocol.cpp calibration_record.cpp
  DEPS nlohmann_json::nlohmann_json ptzcal_calib_core ptzcal_calib_head ptzcal_base_log)

# ptzcald's configuration, validated against the driver table (so ptzctl does not link drivers).
ptzcal_add_library(ptzcal_daemon_config
  SRCS config.cpp
  DEPS ptzcal_daemon_core ptzcal_drivers_registry
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
