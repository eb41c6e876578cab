ptzcal_add_benchmark(drivers_v4l2_bench
  SRCS capture_bench.cpp
  DEPS ptzcal_drivers_v4l2 ptzcal_test_support_v4l2 opencv_imgcodecs)
