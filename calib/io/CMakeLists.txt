# File formats around self-calibration: the matches file reader, the result JSON, the OpenCV and
# ROS exporters and the atomic file writer (docs/matches-format.md, docs/output-formats.md).
ptzcal_add_library(ptzcal_calib_io
  SRCS atomic_file.cpp export.cpp json_util.cpp matches_file.cpp results_file.cpp
  DEPS ptzcal_calib_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
