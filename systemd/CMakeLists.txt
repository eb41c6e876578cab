# systemd units, sysusers and tmpfiles snippets, the example configuration.
set(PTZCAL_DOC_DIR ${CMAKE_INSTALL_FULL_DOCDIR})
set(PTZCAL_SYSTEMD_UNIT_DIR lib/systemd/system CACHE STRING "Where the unit files are installed (relative to the prefix)")
configure_file(ptzcald.service.in ${CMAKE_CURRENT_BINARY_DIR}/ptzcald.service @ONLY)
configure_file(ptzcald.socket.in ${CMAKE_CURRENT_BINARY_DIR}/ptzcald.socket @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ptzcald.service ${CMAKE_CURRENT_BINARY_DIR}/ptzcald.socket
        DESTINATION ${PTZCAL_SYSTEMD_UNIT_DIR})
install(FILES ptzcal.sysusers DESTINATION lib/sysusers.d RENAME ptzcal.conf)
install(FILES ptzcal.tmpfiles DESTINATION lib/tmpfiles.d RENAME ptzcal.conf)
install(FILES ptzcald.toml.example DESTINATION ${CMAKE_INSTALL_FULL_SYSCONFDIR}/ptzcal)
install(FILES visca-ip.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/systemd)
