ptzcal_add_test(calib_io_test
  SRCS matches_file_test.cpp results_file_test.cpp export_test.cpp atomic_file_test.cpp
  DEPS ptzcal_calib_io ptzcal_test_support nlohmann_json::nlohmann_json opencv_core)
# The exports read back by OpenCV itself (FileStorage, projectPoints) against the renderer.
ptzcal_add_test(calib_io_opencv_roundtrip_test
  SRCS export_opencv_roundtrip_test.cpp
  DEPS ptzcal_calib_io ptzcal_calib_vision ptzcal_test_support opencv_core opencv_calib3d)
