# Speed of undistortion per model (target: 1e6 points per model).
ptzcal_add_benchmark(bench_calib_distortion
  SRCS undistort_bench.cpp
  DEPS ptzcal_calib_core)
