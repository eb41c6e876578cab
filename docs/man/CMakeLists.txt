# The manual pages, from scdoc sources: docs/man/NAME.SECTION.scd, one page each. The DRIVER
# OPTIONS of ptzcald.toml(5) (@DRIVER_OPTIONS@) are generated from the driver table itself
# (drivers/registry) by ptzcal_driver_table_scdoc, so the page documents exactly the options,
# types, ranges and defaults the daemon validates.
# scdoc is a small Debian package (install-deps installs it); without it, configure with
# -DPTZCAL_BUILD_MANPAGES=OFF.
if(NOT PTZCAL_BUILD_MANPAGES)
  return()
endif()
find_program(PTZCAL_SCDOC scdoc REQUIRED)

add_executable(ptzcal_driver_table_scdoc driver_table_scdoc.cpp)
target_include_directories(ptzcal_driver_table_scdoc PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(ptzcal_driver_table_scdoc PRIVATE ptzcal_drivers_registry)
ptzcal_target_options(ptzcal_driver_table_scdoc)
set(part ${CMAKE_CURRENT_BINARY_DIR}/driver_options.scd.part)
add_custom_command(OUTPUT ${part}
                   COMMAND ptzcal_driver_table_scdoc > ${part}
                   DEPENDS ptzcal_driver_table_scdoc
                   COMMENT "driver table -> ptzcald.toml(5) DRIVER OPTIONS"
                   VERBATIM)

file(GLOB pages CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.scd)
set(outputs "")
foreach(src IN LISTS pages)
  get_filename_component(page ${src} NAME_WLE)     # ptzcald.8
  string(REGEX MATCH "[0-9]$" section ${page})
  set(scd ${CMAKE_CURRENT_BINARY_DIR}/${page}.scd)
  add_custom_command(OUTPUT ${scd}
                     COMMAND ${CMAKE_COMMAND} -DPAGE=${src} -DPART=${part} -DOUT=${scd}
                             -P ${CMAKE_CURRENT_SOURCE_DIR}/fill_page.cmake
                     DEPENDS ${src} ${part} ${CMAKE_CURRENT_SOURCE_DIR}/fill_page.cmake
                     VERBATIM)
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
