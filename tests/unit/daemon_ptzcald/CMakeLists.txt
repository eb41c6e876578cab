# ptzcald's parts without the binary: the connection layer on socket pairs, the handlers on a
# recording outbox and a fake head.
ptzcal_add_test(daemon_ptzcald_test
  SRCS commands_test.cpp client_connections_test.cpp
  DEPS ptzcal_daemon_server)
