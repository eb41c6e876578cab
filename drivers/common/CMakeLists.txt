# The logger every layer may use (drivers, daemon, tools), with no dependency of its own.
ptzcal_add_library(ptzcal_driver_log
  SRCS log.cpp
  DEPS Threads::Threads)

# The driver interfaces (PtzDriver, FrameSource) and what every driver shares.
ptzcal_add_library(ptzcal_driver_common
  SRCS driver_error.cpp driver_options.cpp soft_limits.cpp clock.cpp
  DEPS ptzcal_driver_log Threads::Threads opencv_core)
