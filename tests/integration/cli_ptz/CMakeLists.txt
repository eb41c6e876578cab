# `ptzcal ptz` against the driver table (runs the real binary).
ptzcal_add_test(cli_ptz_test
  SRCS cli_ptz_test.cpp
  DEPS ptzcal_drivers_registry ptzcal_onvif_sim
  TIMEOUT 120)
add_dependencies(cli_ptz_test ptzcal)
