// SimulatedHead: the pan-tilt-zoom head of a simulated IP camera, shared by the servers that
// expose it (the ONVIF PTZ service of onvif_sim_server.h, the RTSP stream of `ptzcal sim-ip`),
// so that what the stream shows is where the PTZ service moved the head. Each axis is the motion
// model of the simulated serial cameras (drivers/sim/motion.h: trapezoidal velocity profile,
// end stops, settling). The state advances lazily to the present on every call, so an idle head
// costs nothing. Thread-safe: every member takes the head's mutex.
//
// Angles are the project's (pan positive to the right, tilt positive up); zoom is 0 (wide) .. 1
// (tele). How a camera's ONVIF spaces map onto these is the server's business, not the head's.
#pragma once

#include <chrono>
#include <mutex>
#include <optional>

#include "drivers/sim/motion.h"

namespace ptzcal::sim_ip {

struct SimulatedHeadParams {
  drivers::sim::AxisParams pan{.max_speed = 120.0, .accel = 600.0, .min = -170.0, .max = 170.0, .settle_s = 0.02};
  drivers::sim::AxisParams tilt{.max_speed = 90.0, .accel = 450.0, .min = -30.0, .max = 90.0, .settle_s = 0.02};
  drivers::sim::AxisParams zoom{.max_speed = 0.8, .accel = 4.0, .min = 0.0, .max = 1.0, .settle_s = 0.02};
};

struct SimulatedHeadState {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double zoom = 0.0;  // 0 = wide, 1 = tele
  bool pan_tilt_moving = false;
  bool zoom_moving = false;
};

class SimulatedHead {
 public:
  explicit SimulatedHead(SimulatedHeadParams params = {});

  // The state now (the motion advanced to the present).
  SimulatedHeadState State();
  const SimulatedHeadParams& params() const { return params_; }

  // Position mode: an axis left empty keeps what it is doing. Speeds are fractions (0, 1] of each
  // axis' maximum. Targets beyond the end stops stop at them.
  void MoveTo(std::optional<double> pan_deg, std::optional<double> tilt_deg, std::optional<double> zoom,
              double pan_tilt_speed = 1.0, double zoom_speed = 1.0);
  // Velocity mode: signed fractions of each axis' maximum, 0 = decelerate and hold.
  void SetVelocity(double pan, double tilt, double zoom);
  void Stop(bool pan_tilt, bool zoom);
  // Teleports the head (tests' starting poses).
  void SetPose(double pan_deg, double tilt_deg, double zoom);

 private:
  void AdvanceLocked();
  const SimulatedHeadParams params_;
  std::mutex mutex_;
  drivers::sim::SimAxis pan_, tilt_, zoom_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace ptzcal::sim_ip
