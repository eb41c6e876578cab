ptzcal_add_executable(ptzctl
  SRCS main.cpp
  DEPS ptzcal_daemon_core)
install(TARGETS ptzctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
