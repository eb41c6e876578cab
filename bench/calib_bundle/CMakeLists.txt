# Rotating-camera bundle: Hartley Tables 2, 5, 8 and Section 13, the Cramer-Rao table (harness),
# and Google Benchmark timings.
ptzcal_add_benchmark(calib_bundle_harness HARNESS
  SRCS bundle_harness.cpp
  DEPS ptzcal_calib_bundle ptzcal_calib_geometry_experiment)
ptzcal_add_benchmark(calib_bundle_bench
  SRCS bundle_bench.cpp
  DEPS ptzcal_calib_bundle)
