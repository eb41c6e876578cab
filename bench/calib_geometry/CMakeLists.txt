# Speed (Google Benchmark) and the Hartley accuracy harness (Tables 1, 3, 4, 8).
ptzcal_add_benchmark(bench_geometry
  SRCS geometry_bench.cpp
  DEPS ptzcal_calib_geometry ptzcal_calib_geometry_experiment)
ptzcal_add_benchmark(bench_hartley_tables HARNESS
  SRCS hartley_tables.cpp
  DEPS ptzcal_calib_geometry ptzcal_calib_geometry_experiment)
