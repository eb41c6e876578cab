# Simulated serial cameras on a pty (and VISCA over loopback UDP), with motion model, fault
# injection and transcripts: used by tests, by `ptzcal ptz --simulate` and by the daemon.
ptzcal_add_library(ptzcal_drivers_sim
  SRCS motion.cpp transcript.cpp sim_device.cpp sim_pelco_d.cpp sim_visca.cpp simulate_option.cpp
  DEPS ptzcal_serial_port ptzcal_drivers_pelco_d ptzcal_drivers_visca Threads::Threads)
