# systemd units, sysusers and tmpfiles snippets, the default configuration and the files the units'
# Documentation= points at.
#
# Every path in a unit is written at INSTALL time, from the prefix the install uses, so that
# `cmake --install build --prefix P` (and CPack, which installs with prefix /usr) gets units that
# run P's ptzcald with P's configuration. The units and snippets go where systemd reads them,
# whatever the prefix (docs/packaging.md): for /usr the directories systemd's own pkg-config file
# names; for any other prefix the local administrator's /etc/systemd/system, /etc/sysusers.d and
# /etc/tmpfiles.d. The three cache variables below override that (absolute paths; DESTDIR applies).
set(PTZCAL_SYSTEMD_UNIT_DIR "" CACHE PATH "Where the unit files go (empty: see systemd/CMakeLists.txt)")
set(PTZCAL_SYSUSERS_DIR "" CACHE PATH "Where the sysusers.d snippet goes (empty: see systemd/CMakeLists.txt)")
set(PTZCAL_TMPFILES_DIR "" CACHE PATH "Where the tmpfiles.d snippet goes (empty: see systemd/CMakeLists.txt)")

# The directories of systemd itself, for prefix /usr (Debian 12: /lib/systemd/system,
# /usr/lib/sysusers.d, /usr/lib/tmpfiles.d).
pkg_get_variable(PTZCAL_SYSTEMD_SYSTEM_UNIT_DIR systemd systemdsystemunitdir)
pkg_get_variable(PTZCAL_SYSTEMD_SYSUSERS_DIR systemd sysusersdir)
pkg_get_variable(PTZCAL_SYSTEMD_TMPFILES_DIR systemd tmpfilesdir)
foreach(v UNIT:/usr/lib/systemd/system SYSUSERS:/usr/lib/sysusers.d TMPFILES:/usr/lib/tmpfiles.d)
  string(REPLACE ":" ";" kv ${v})
  list(GET kv 0 k)
  list(GET kv 1 fallback)
  if(k STREQUAL "UNIT")
    set(var PTZCAL_SYSTEMD_SYSTEM_UNIT_DIR)
  else()
    set(var PTZCAL_SYSTEMD_${k}_DIR)
  endif()
  if(NOT ${var})
    set(${var} ${fallback})
  endif()
endforeach()

configure_file(install_units.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/install_units.cmake @ONLY)
install(SCRIPT ${CMAKE_CURRENT_BINARY_DIR}/install_units.cmake COMPONENT runtime)

# The units' Documentation= targets, and the reference the man pages point to.
install(FILES ${PROJECT_SOURCE_DIR}/docs/protocol.md ${PROJECT_SOURCE_DIR}/docs/config.md
              ${PROJECT_SOURCE_DIR}/docs/quickstart.md ${PROJECT_SOURCE_DIR}/docs/troubleshooting.md
              ${PROJECT_SOURCE_DIR}/docs/telemetry.md ${PROJECT_SOURCE_DIR}/docs/systemd.md
        DESTINATION ${CMAKE_INSTALL_DOCDIR} COMPONENT runtime)
install(FILES visca-ip.conf onvif.conf rtsp.conf DESTINATION ${CMAKE_INSTALL_DOCDIR}/systemd COMPONENT runtime)

# The units as they install for this build's configured prefix, for tests that read them.
set(PTZCAL_UNIT_SBINDIR ${CMAKE_INSTALL_FULL_SBINDIR})
