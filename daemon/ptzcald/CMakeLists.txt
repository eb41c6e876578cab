# The metrics and their Prometheus text (no dependencies, so that its test links in a moment).
ptzcal_add_library(ptzcal_daemon_metrics
  SRCS metrics.cpp)

# The journald sink of the logger (sd_journal_sendv), used when the journal is ptzcald's stderr.
ptzcal_add_library(ptzcal_daemon_journal
  SRCS journal_sink.cpp
  DEPS ptzcal_base_log PkgConfig::SYSTEMD)

# ptzcald: the event loop, the device thread, recalibration jobs, the state store. The drivers
# come from the driver table (drivers/registry); nothing here includes tools/.
ptzcal_add_library(ptzcal_daemon_server
  SRCS server.cpp client_connections.cpp server_state.cpp commands.cpp commands_head.cpp
       commands_job.cpp commands_calibration.cpp commands_admin.cpp drift_watch.cpp json_shapes.cpp
       zoom_query.cpp errors.cpp telemetry.cpp device_worker.cpp recalibration_job.cpp calibration_store.cpp hardware.cpp
       frame_solver.cpp drift_monitor.cpp head_motion.cpp zoom_bootstrap.cpp pointing.cpp job_head.cpp
  DEPS ptzcal_daemon_core ptzcal_daemon_config ptzcal_drivers_registry ptzcal_driver_common ptzcal_drivers_mock
       ptzcal_calib_zoom ptzcal_calib_io ptzcal_calib_vision ptzcal_calib_imagecal ptzcal_calib_pantilt
       ptzcal_calib_head ptzcal_daemon_metrics ptzcal_daemon_journal PkgConfig::SYSTEMD opencv_core)
ptzcal_add_executable(ptzcald
  SRCS main.cpp
  DEPS ptzcal_daemon_server ptzcal_version)
install(TARGETS ptzcald RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
