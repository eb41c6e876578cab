# ptzcald's parts without the binary: the connection layer on socket pairs, the handlers on a
# recording outbox and a fake head, the head's motion, the zoom bootstrap, the pointing plans.
ptzcal_add_test(daemon_ptzcald_test
  SRCS commands_test.cpp client_connections_test.cpp device_worker_test.cpp head_motion_test.cpp zoom_bootstrap_test.cpp pointing_test.cpp
  DEPS ptzcal_daemon_server ptzcal_daemon_vision ptzcal_calib_vision ptzcal_drivers_mock)
