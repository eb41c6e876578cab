# A recalibration's wall time beside the head's pure motion time through the same plan (runs the
# real ptzcald through the test fixture, so only with tests enabled).
if(TARGET ptzcal_daemon_fixture)
  ptzcal_add_benchmark(recalibration_time_bench HARNESS
    SRCS recalibration_time_bench.cpp
    DEPS ptzcal_daemon_fixture)
  add_dependencies(recalibration_time_bench ptzcald)
endif()
