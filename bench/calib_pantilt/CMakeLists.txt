# Kim-Hong Section 4.1 / Fig. 1 reproduction (prints tables, writes PNG plots) and speed benchmarks.
ptzcal_add_benchmark(bench_kim_hong_fig1 HARNESS
  SRCS kim_hong_fig1.cpp
  DEPS ptzcal_calib_pantilt opencv_core opencv_imgproc opencv_imgcodecs)
ptzcal_add_benchmark(bench_pan_tilt
  SRCS pan_tilt_benchmark.cpp
  DEPS ptzcal_calib_pantilt ptzcal_calib_geometry)
