# Ma, Chen & Moore Table II ("public" rows, Zhang's data) side by side with ours: a harness that
# prints a table (not a Google Benchmark binary).
ptzcal_add_benchmark(bench_calib_target_table2 HARNESS
  SRCS table2_harness.cpp
  DEPS ptzcal_calib_target ptzcal_calib_core)
target_compile_definitions(bench_calib_target_table2 PRIVATE
  PTZCAL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
