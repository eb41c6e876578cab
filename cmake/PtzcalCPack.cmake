# Debian packages with CPack's DEB generator, from the build tree as it is (no second build):
#   cpack --config build/default/CPackConfig.cmake -B build/default/packages
# Two packages, from the two install components (docs/packaging.md):
#   ptzcal          the programs, units, sysusers/tmpfiles snippets, configuration, manual pages,
#                   completion and documentation (component runtime);
#   libptzcal-dev   the static archives, headers, CMake package and ptzcal.pc (component dev).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ptzcal)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "ptzcal developers <ptzcal@example.invalid>")
set(CPACK_PACKAGE_VENDOR "ptzcal developers")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
# gzip: the archives are tens of MB and xz would cost CI a minute for nothing.
set(CPACK_DEBIAN_COMPRESSION_TYPE gzip)

set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME ptzcal)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# systemd-sysusers and systemd-tmpfiles run in postinst; deb-systemd-helper enables the socket.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "systemd, init-system-helpers (>= 1.52)")
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION
    "PTZ camera calibration daemon and tools
 ptzcald drives pan-tilt-zoom camera heads (Pelco-D, VISCA, CANopen CiA 402,
 UVC) and keeps the camera calibrated online; ptzctl talks to it over a Unix
 socket; ptzcal calibrates offline from images, matches or a planar target.")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA
    ${PROJECT_SOURCE_DIR}/packaging/debian/conffiles
    ${PROJECT_SOURCE_DIR}/packaging/debian/postinst
    ${PROJECT_SOURCE_DIR}/packaging/debian/prerm
    ${PROJECT_SOURCE_DIR}/packaging/debian/postrm)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_DEV_PACKAGE_NAME libptzcal-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
# What the CMake package's find_dependency() and ptzcal.pc's Requires need.
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "libeigen3-dev (>= 3.4), libceres-dev (>= 2.1), libopencv-dev (>= 4.6), nlohmann-json3-dev (>= 3.10), libgoogle-glog-dev")
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "PTZ camera drivers and self-calibration library (development files)
 Static libraries ptzcal::calib (camera and distortion models, homographies,
 Kim-Hong pan-tilt closed form, Hartley's linear methods, Ceres refinement)
 and ptzcal::drivers (Pelco-D, VISCA, CiA 402, V4L2/UVC, the mock head),
 their headers, a CMake package and a pkg-config file.")

# Debian policy's copyright file and changelog, per package.
foreach(pkg ptzcal libptzcal-dev)
  if(pkg STREQUAL "ptzcal")
    set(component runtime)
  else()
    set(component dev)
  endif()
  install(FILES ${PROJECT_SOURCE_DIR}/packaging/debian/copyright
          DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${pkg} COMPONENT ${component})
  set(changelog ${PROJECT_BINARY_DIR}/packaging/${pkg}/changelog.Debian.gz)
  file(MAKE_DIRECTORY ${PROJECT_BINARY_DIR}/packaging/${pkg})
  set(pkg ${pkg})
  configure_file(${PROJECT_SOURCE_DIR}/packaging/debian/changelog.in
                 ${PROJECT_BINARY_DIR}/packaging/${pkg}/changelog.Debian @ONLY)
  # gzip -n: no name or time stamp, so the package is reproducible (lintian asks for -9n).
  execute_process(COMMAND gzip -9nf ${PROJECT_BINARY_DIR}/packaging/${pkg}/changelog.Debian)
  install(FILES ${changelog} DESTINATION ${CMAKE_INSTALL_DATAROOTDIR}/doc/${pkg} COMPONENT ${component})
endforeach()

include(CPack)
