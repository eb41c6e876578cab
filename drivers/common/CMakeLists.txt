# The driver interfaces (PtzDriver, FrameSource) and what every driver shares.
ptzcal_add_library(ptzcal_driver_common
  SRCS driver_error.cpp
  DEPS Threads::Threads)
