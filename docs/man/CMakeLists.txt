# The manual pages, from scdoc sources: docs/man/NAME.SECTION.scd, one page each. The driver
# options of ptzcald.toml(5) (@DRIVER_OPTIONS@) come from driver_options.scd.part.
# scdoc is a small Debian package (install-deps installs it); without it, configure with
# -DPTZCAL_BUILD_MANPAGES=OFF.
if(NOT PTZCAL_BUILD_MANPAGES)
  return()
endif()
find_program(PTZCAL_SCDOC scdoc REQUIRED)
file(GLOB pages CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.scd)
set(part ${CMAKE_CURRENT_SOURCE_DIR}/driver_options.scd.part)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${part})
file(READ ${part} DRIVER_OPTIONS)
string(STRIP "${DRIVER_OPTIONS}" DRIVER_OPTIONS)
set(outputs "")
foreach(src IN LISTS pages)
  get_filename_component(page ${src} NAME_WLE)     # ptzcald.8
  string(REGEX MATCH "[0-9]$" section ${page})
  set(scd ${CMAKE_CURRENT_BINARY_DIR}/${page}.scd)
  configure_file(${src} ${scd} @ONLY)
  # Compressed, as Debian policy (and lintian) asks; gzip -n: no name or time stamp inside, so the
  # page is the same bytes on every build.
  set(out ${CMAKE_CURRENT_BINARY_DIR}/${page}.gz)
  add_custom_command(OUTPUT ${out}
                     COMMAND ${PTZCAL_SCDOC} < ${scd} > ${CMAKE_CURRENT_BINARY_DIR}/${page}
                     COMMAND gzip -9nf ${CMAKE_CURRENT_BINARY_DIR}/${page}
                     DEPENDS ${scd}
                     COMMENT "scdoc ${page}"
                     VERBATIM)
  list(APPEND outputs ${out})
  install(FILES ${out} DESTINATION ${CMAKE_INSTALL_MANDIR}/man${section} COMPONENT runtime)
endforeach()
add_custom_target(ptzcal_manpages ALL DEPENDS ${outputs})
