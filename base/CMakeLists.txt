# The base layer every other layer may use: logging with categories and one sink.
ptzcal_add_library(ptzcal_base
  SRCS log.cpp
  DEPS Threads::Threads)
