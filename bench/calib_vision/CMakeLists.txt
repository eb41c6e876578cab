# Google Benchmark of the image front end: rendering, detect+match per detector, robust
# homography per method, lines.
ptzcal_add_benchmark(calib_vision_bench
  SRCS vision_bench.cpp
  DEPS ptzcal_calib_vision)
