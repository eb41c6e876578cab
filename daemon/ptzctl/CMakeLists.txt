ptzcal_add_executable(ptzctl
  SRCS main.cpp
  DEPS ptzcal_daemon_core ptzcal_version)
install(TARGETS ptzctl RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
