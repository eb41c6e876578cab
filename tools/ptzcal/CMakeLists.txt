# The `ptzcal` tool. Each subcommand is a cmd_<name>.cpp that registers itself (command.h); helpers
# they share sit beside them. `ptzcal ptz` takes its drivers from the driver table
# (drivers/registry), the same table ptzcald reads its [ptz] section with.
file(GLOB PTZCAL_COMMAND_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM PTZCAL_COMMAND_SRCS ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
set(PTZCAL_TOOL_DEPS ptzcal_calib_core ptzcal_drivers_registry nlohmann_json::nlohmann_json ptzcal_version)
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
# `ptzcal sim-ip`: the simulated IP camera's two servers (tools/onvif_sim, tools/rtsp_sim).
target_link_libraries(ptzcal PRIVATE ptzcal_onvif_sim ptzcal_tools_rtsp_sim)
install(TARGETS ptzcal RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
