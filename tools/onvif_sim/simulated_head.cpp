#include "tools/onvif_sim/simulated_head.h"

namespace ptzcal::sim_ip {

SimulatedHead::SimulatedHead(SimulatedHeadParams params)
    : params_(params), pan_(params.pan), tilt_(params.tilt), zoom_(params.zoom),
      last_(std::chrono::steady_clock::now()) {}

void SimulatedHead::AdvanceLocked() {
  const auto now = std::chrono::steady_clock::now();
  const double dt = std::chrono::duration<double>(now - last_).count();
  last_ = now;
  // Integrated only when someone looks, so an idle head costs no thread and no wake-up.
  for (auto* axis : {&pan_, &tilt_, &zoom_}) axis->Advance(dt);
}

SimulatedHeadState SimulatedHead::State() {
  std::lock_guard lock(mutex_);
  AdvanceLocked();
  return {pan_.position(), tilt_.position(), zoom_.position(), pan_.moving() || tilt_.moving(), zoom_.moving()};
}

void SimulatedHead::MoveTo(std::optional<double> pan_deg, std::optional<double> tilt_deg, std::optional<double> zoom,
                           double pan_tilt_speed, double zoom_speed) {
  std::lock_guard lock(mutex_);
  AdvanceLocked();
  if (pan_deg) pan_.SetTarget(*pan_deg, pan_tilt_speed);
  if (tilt_deg) tilt_.SetTarget(*tilt_deg, pan_tilt_speed);
  if (zoom) zoom_.SetTarget(*zoom, zoom_speed);
}

void SimulatedHead::SetVelocity(double pan, double tilt, double zoom) {
  std::lock_guard lock(mutex_);
  AdvanceLocked();
  pan_.SetVelocity(pan);
  tilt_.SetVelocity(tilt);
  zoom_.SetVelocity(zoom);
}

void SimulatedHead::Stop(bool pan_tilt, bool zoom) {
  std::lock_guard lock(mutex_);
  AdvanceLocked();
  if (pan_tilt) {
    pan_.SetVelocity(0.0);
    tilt_.SetVelocity(0.0);
  }
  if (zoom) zoom_.SetVelocity(0.0);
}

void SimulatedHead::SetPose(double pan_deg, double tilt_deg, double zoom) {
  std::lock_guard lock(mutex_);
  AdvanceLocked();
  pan_.set_position(pan_deg);
  tilt_.set_position(tilt_deg);
  zoom_.set_position(zoom);
}

}  // namespace ptzcal::sim_ip
