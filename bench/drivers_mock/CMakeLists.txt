# The mock camera's cost per grab: the first grab (module, scene, a cold frame), new views,
# the same view again, and the memory it keeps.
ptzcal_add_benchmark(mock_grab_bench HARNESS
  SRCS mock_grab_bench.cpp
  DEPS ptzcal_drivers_mock)
