#include "drivers/sim/motion.h"

#include <algorithm>
#include <cmath>

namespace ptzcal::drivers::sim {

void SimAxis::SetTarget(double target, double speed_fraction) {
  target_mode_ = true;
  target_ = std::clamp(target, p_.min, p_.max);
  cmd_speed_ = p_.max_speed * std::clamp(speed_fraction, 0.01, 1.0);
}

void SimAxis::SetVelocity(double fraction) {
  target_mode_ = false;
  cmd_speed_ = p_.max_speed * std::clamp(fraction, -1.0, 1.0);
}

void SimAxis::Advance(double dt_s) {
  // Sub-steps of at most 1 ms keep the profile accurate whatever the caller's tick.
  while (dt_s > 0) {
    double dt = std::min(dt_s, 0.001);
    Step(dt);
    dt_s -= dt;
  }
}

void SimAxis::Step(double dt) {
  bool was_moving = vel_ != 0.0;
  double desired;
  if (target_mode_) {
    double err = target_ - pos_;
    if (std::fabs(err) <= std::fabs(vel_) * dt + 1e-9 && std::fabs(vel_) <= p_.accel * dt * 2 + 1e-9) {
      pos_ = target_;
      vel_ = 0.0;
      if (was_moving) settle_left_ = p_.settle_s;
      settle_left_ = std::max(0.0, settle_left_ - dt);
      return;
    }
    // Brake in time: the speed from which we can still stop within the remaining distance.
    double brake = std::sqrt(2.0 * p_.accel * std::fabs(err));
    desired = std::copysign(std::min(cmd_speed_, brake), err);
  } else {
    desired = cmd_speed_;
  }
  double dv = std::clamp(desired - vel_, -p_.accel * dt, p_.accel * dt);
  vel_ += dv;
  pos_ += vel_ * dt;
  if (target_mode_ && ((vel_ > 0 && pos_ > target_) || (vel_ < 0 && pos_ < target_))) {
    pos_ = target_;
    vel_ = 0.0;
    settle_left_ = p_.settle_s;
  }
  if (pos_ > p_.max || pos_ < p_.min) {
    pos_ = std::clamp(pos_, p_.min, p_.max);
    vel_ = 0.0;
    cmd_speed_ = 0.0;
    settle_left_ = p_.settle_s;
  }
  if (vel_ == 0.0 && was_moving && !target_mode_) settle_left_ = p_.settle_s;
  if (vel_ == 0.0) settle_left_ = std::max(0.0, settle_left_ - dt);
}

}  // namespace ptzcal::drivers::sim
