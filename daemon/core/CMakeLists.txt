# What ptzcald and ptzctl share: the protocol codec, logging, the configuration, the calibration
# record.
ptzcal_add_library(ptzcal_daemon_core
  SRCS log.cpp protocol.cpp config.cpp calibration_record.cpp
  DEPS nlohmann_json::nlohmann_json ptzcal_calib_core ptzcal_calib_head
  PRIVATE_DEPS tomlplusplus::tomlplusplus)
