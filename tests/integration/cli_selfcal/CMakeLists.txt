# Runs the built `ptzcal` binary (selfcal and synth) and checks exit codes, stdout and files.
ptzcal_add_test(cli_selfcal_test
  SRCS cli_selfcal_test.cpp
  DEPS ptzcal_calib_io ptzcal_calib_imagecal ptzcal_daemon_server ptzcal_daemon_vision ptzcal_test_support nlohmann_json::nlohmann_json
       opencv_core opencv_imgcodecs
  LABELS integration)
if(TARGET ptzcal)
  add_dependencies(cli_selfcal_test ptzcal)
endif()
target_compile_definitions(cli_selfcal_test PRIVATE PTZCAL_EXE="$<TARGET_FILE:ptzcal>")
