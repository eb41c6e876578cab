# The `ptzcal` tool. Each subcommand is a cmd_<name>.cpp that registers itself (command.h); helpers
# they share sit beside them. The PTZ driver registry and its makers (ptz_driver_makers.h) form an
# object library of their own, linked by ptzcald too, so that a [ptz] table in ptzcald.toml and the
# options of `ptzcal ptz` build the very same drivers.
set(PTZCAL_MAKER_SRCS command.cpp ptz_driver_makers.cpp ptz_makers_serial.cpp cmd_ptz_hw.cpp)
add_library(ptzcal_ptz_makers OBJECT ${PTZCAL_MAKER_SRCS})
ptzcal_target_layer_includes(ptzcal_ptz_makers PUBLIC)
target_link_libraries(ptzcal_ptz_makers PUBLIC ptzcal_drivers_serial ptzcal_drivers_v4l2 ptzcal_drivers_can)
ptzcal_target_options(ptzcal_ptz_makers)

file(GLOB PTZCAL_COMMAND_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM PTZCAL_COMMAND_SRCS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
foreach(src IN LISTS PTZCAL_MAKER_SRCS)
  list(REMOVE_ITEM PTZCAL_COMMAND_SRCS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
endforeach()
set(PTZCAL_TOOL_DEPS ptzcal_calib_core ptzcal_ptz_makers nlohmann_json::nlohmann_json ptzcal_version)
foreach(lib IN ITEMS ptzcal_calib_geometry ptzcal_calib_pantilt ptzcal_calib_bundle ptzcal_calib_io
                     ptzcal_calib_selfcal ptzcal_calib_target ptzcal_calib_synthetic ptzcal_calib_vision
                     ptzcal_calib_imagecal ptzcal_calib_mosaic
                     ptzcal_driver_common ptzcal_drivers_serial ptzcal_drivers_v4l2
                     ptzcal_drivers_can ptzcal_drivers_mock)
  if(TARGET ${lib})
    list(APPEND PTZCAL_TOOL_DEPS ${lib})
  endif()
endforeach()
ptzcal_add_executable(ptzcal
  SRCS main.cpp ${PTZCAL_COMMAND_SRCS}
  DEPS ${PTZCAL_TOOL_DEPS})
install(TARGETS ptzcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
