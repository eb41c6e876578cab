ptzcal_add_test(calib_selfcal_test
  SRCS selfcal_test.cpp
  DEPS ptzcal_calib_selfcal ptzcal_calib_geometry_experiment ptzcal_test_support
       nlohmann_json::nlohmann_json)
