# The `ptzcal` tool's own helpers, compiled from their sources (the tool is an executable).
ptzcal_add_test(tools_progress_display_test
  SRCS progress_display_test.cpp ${PROJECT_SOURCE_DIR}/tools/ptzcal/progress_display.cpp)
