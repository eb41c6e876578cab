ptzcal_add_test(calib_target_test
  SRCS planar_calibration_test.cpp planar_residual_test.cpp point_file_test.cpp
  DEPS ptzcal_calib_target ptzcal_calib_geometry ptzcal_calib_core ptzcal_test_support)

# `ptzcal target` end to end; built only where the CLI target exists (tools/ come before tests/).
if(TARGET ptzcal)
  ptzcal_add_test(calib_target_cli_test
    SRCS cmd_target_test.cpp
    DEPS nlohmann_json::nlohmann_json)
  target_compile_definitions(calib_target_cli_test PRIVATE PTZCAL_CLI="$<TARGET_FILE:ptzcal>")
  add_dependencies(calib_target_cli_test ptzcal)
endif()
