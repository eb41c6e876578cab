# ptzcald round trips, idle cost and recalibration time (needs the test fixture that runs the real
# daemon, so only with tests enabled).
if(TARGET ptzcal_daemon_fixture)
  ptzcal_add_benchmark(daemon_bench HARNESS
    SRCS daemon_bench.cpp
    DEPS ptzcal_daemon_fixture)
  add_dependencies(daemon_bench ptzcald)
endif()
