# The head terms' Monte Carlo: normalised errors of every term over 100 synthetic jobs.
ptzcal_add_benchmark(calib_head_monte_carlo HARNESS
  SRCS head_monte_carlo.cpp
  DEPS ptzcal_calib_bundle)
