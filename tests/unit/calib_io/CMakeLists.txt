ptzcal_add_test(calib_io_test
  SRCS matches_file_test.cpp results_file_test.cpp export_test.cpp atomic_file_test.cpp
  DEPS ptzcal_calib_io ptzcal_test_support nlohmann_json::nlohmann_json opencv_core)
