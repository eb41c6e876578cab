// SimAxis: the motion model of one axis of a simulated head: a trapezoidal velocity profile with
// a maximum speed and acceleration, hard end stops, a settling time after arrival, and a position
// that can be read in encoder steps. Used by the simulated Pelco-D dome and VISCA camera.
#pragma once

namespace ptzcal::drivers::sim {

struct AxisParams {
  double max_speed = 100.0;   // units per second
  double accel = 400.0;       // units per second^2
  double min = -180.0;        // hard end stops
  double max = 180.0;
  double settle_s = 0.02;     // still "moving" this long after arrival
};

class SimAxis {
 public:
  explicit SimAxis(AxisParams params = {}) : p_(params) {}

  // Position mode: go to target at speed_fraction (0, 1] of the maximum.
  void SetTarget(double target, double speed_fraction = 1.0);
  // Velocity mode: signed fraction of the maximum, 0 = decelerate and hold.
  void SetVelocity(double fraction);
  void Advance(double dt_s);

  double position() const { return pos_; }
  void set_position(double pos) { pos_ = pos; vel_ = 0; target_mode_ = false; settle_left_ = 0; }
  bool moving() const { return vel_ != 0.0 || settle_left_ > 0.0 || (target_mode_ && pos_ != target_); }
  double velocity() const { return vel_; }
  const AxisParams& params() const { return p_; }

 private:
  void Step(double dt);
  AxisParams p_;
  double pos_ = 0.0;
  double vel_ = 0.0;
  bool target_mode_ = false;
  double target_ = 0.0;
  double cmd_speed_ = 0.0;  // position mode speed limit, or velocity mode signed velocity
  double settle_left_ = 0.0;
};

}  // namespace ptzcal::drivers::sim
