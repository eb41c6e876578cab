# ptzcald's footprint (READY after exec, idle RSS and CPU, peak RSS in a recalibration) and round
# trips. It runs the real daemon binaries, ptzcald and ptzcald_fakes (the daemon with the fake V4L2
# device linked in), so it needs the tests' targets.
if(TARGET ptzcal_daemon_fixture AND TARGET ptzcald_fakes)
  ptzcal_add_benchmark(daemon_bench HARNESS
    SRCS daemon_bench.cpp
    DEPS ptzcal_daemon_fixture)
  target_compile_definitions(daemon_bench PRIVATE PTZCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(daemon_bench ptzcald ptzcald_fakes)
endif()
