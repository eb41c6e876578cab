# ptzcald's footprint (READY after exec, idle RSS and CPU, peak RSS in a recalibration) and round
# trips, on the real daemon: ptzcald itself, and ptzcald_v4l2_fake (the same main with the fake
# V4L2 device linked in) for the real-driver configuration. Needs the tests' fixture and fakes.
if(TARGET ptzcal_daemon_fixture AND TARGET ptzcal_test_support_v4l2)
  add_executable(ptzcald_v4l2_fake ${PROJECT_SOURCE_DIR}/daemon/ptzcald/main.cpp ptzcald_v4l2_fake.cpp)
  target_compile_definitions(ptzcald_v4l2_fake PRIVATE PTZCALD_NO_MAIN)
  target_include_directories(ptzcald_v4l2_fake PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(ptzcald_v4l2_fake PRIVATE ptzcal_daemon_server ptzcal_version ptzcal_test_support_v4l2)
  ptzcal_target_options(ptzcald_v4l2_fake)

  ptzcal_add_benchmark(daemon_bench HARNESS
    SRCS daemon_bench.cpp
    DEPS ptzcal_daemon_fixture)
  target_compile_definitions(daemon_bench PRIVATE PTZCAL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  add_dependencies(daemon_bench ptzcald ptzcald_v4l2_fake)
endif()
