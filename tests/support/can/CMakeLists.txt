# FakeCanIo (SocketCAN on a SOCK_SEQPACKET socketpair) and the CiA 402 drive simulator.
ptzcal_add_library(ptzcal_test_support_can
  SRCS fake_can_io.cpp cia402_drive_sim.cpp
  DEPS ptzcal_drivers_can Threads::Threads)
