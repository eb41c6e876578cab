# The driver interfaces (PtzDriver, FrameSource) and what every driver shares.
ptzcal_add_library(ptzcal_driver_common
  SRCS driver_error.cpp driver_options.cpp soft_limits.cpp clock.cpp
  DEPS ptzcal_base_log Threads::Threads)
