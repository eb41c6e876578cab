# The base layer every other layer may use: logging with categories and one sink. It links
# nothing of ours.
ptzcal_add_library(ptzcal_base_log
  SRCS log.cpp
  DEPS Threads::Threads)
