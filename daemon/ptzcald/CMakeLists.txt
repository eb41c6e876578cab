# The metrics and their Prometheus text (no dependencies, so that its test links in a moment).
ptzcal_add_library(ptzcal_daemon_metrics
  SRCS metrics.cpp)

# The journald sink of the logger (sd_journal_sendv), used when the journal is ptzcald's stderr.
ptzcal_add_library(ptzcal_daemon_journal
  SRCS journal_sink.cpp
  DEPS ptzcal_base_log PkgConfig::SYSTEMD)

# Where the library's error codes become the daemon's (both sides of the vision module use it;
# the drivers' side, errors.cpp, counts device errors and stays in ptzcald).
ptzcal_add_library(ptzcal_daemon_errors
  SRCS errors_calib.cpp
  DEPS ptzcal_daemon_core ptzcal_driver_common)

# The vision and solver code of ptzcald (features, bootstrap measurements, the frame solver, the
# head estimate, the drift check): OpenCV and Ceres. ptzcald reaches it only through the module
# ptzcal_vision.so (vision.h), loaded at the first use; tests link the library directly.
ptzcal_add_library(ptzcal_daemon_vision
  SRCS frame_solver.cpp job_head.cpp zoom_bootstrap.cpp drift_monitor.cpp
  DEPS ptzcal_daemon_core ptzcal_daemon_config ptzcal_daemon_errors ptzcal_driver_common ptzcal_calib_vision
       ptzcal_calib_imagecal ptzcal_calib_pantilt ptzcal_calib_bundle ptzcal_calib_head opencv_core)
ptzcal_add_module(ptzcal_vision
  SRCS vision_module.cpp
  DEPS ptzcal_daemon_vision)

# ptzcald: the event loop, the device thread, recalibration jobs, the state store. The drivers
# come from the driver table (drivers/registry); nothing here includes tools/. Nothing here links
# OpenCV or Ceres code: the vision module and the mock camera's renderer module are loaded on
# first use (and built first, so that whatever links this finds them in the build tree).
ptzcal_add_library(ptzcal_daemon_server
  SRCS server.cpp client_connections.cpp server_state.cpp commands.cpp commands_head.cpp
       commands_job.cpp commands_calibration.cpp commands_admin.cpp drift_watch.cpp json_shapes.cpp
       zoom_query.cpp telemetry.cpp device_worker.cpp recalibration_job.cpp calibration_store.cpp hardware.cpp
       head_motion.cpp pointing.cpp vision.cpp errors.cpp
  DEPS ptzcal_daemon_core ptzcal_daemon_config ptzcal_daemon_errors ptzcal_drivers_registry ptzcal_driver_common
       ptzcal_drivers_mock ptzcal_calib_zoom ptzcal_calib_io ptzcal_calib_head ptzcal_daemon_metrics
       ptzcal_daemon_journal ptzcal_base_module_loader PkgConfig::SYSTEMD)
add_dependencies(ptzcal_daemon_server ptzcal_vision ptzcal_mock_camera)
ptzcal_add_executable(ptzcald
  SRCS main.cpp
  DEPS ptzcal_daemon_server ptzcal_version)
# Static archives bring their external libraries onto the link line whether or not ptzcald uses
# their code (calib_head names Ceres for its fits); only what is referenced becomes NEEDED.
target_link_options(ptzcald PRIVATE -Wl,--as-needed)
install(TARGETS ptzcald RUNTIME DESTINATION ${CMAKE_INSTALL_SBINDIR})
