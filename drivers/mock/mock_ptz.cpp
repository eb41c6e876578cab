#include "drivers/mock/mock_ptz.h"

#include <algorithm>
#include <cmath>

namespace ptzcal::drivers {
namespace {

constexpr double kEpsDeg = 1e-9;

Result<void> CheckFinite(double v, const char* what) {
  if (!std::isfinite(v)) return MakeError(Errc::kInvalidArgument, std::string(what) + " is not finite");
  return {};
}

}  // namespace

MockPtz::MockPtz(MockPtzOptions options, Clock* clock) : options_(options), clock_(clock) {}

Result<void> MockPtz::Open() {
  std::lock_guard lock(mutex_);
  open_ = true;
  last_ns_ = clock_->NowNs();
  history_.clear();
  history_.push_back({last_ns_, pan_.pos, tilt_.pos, zoom_.pos});
  return {};
}

double MockPtz::PanToMotor(double reported) const { return reported / options_.pan_encoder_scale; }
double MockPtz::TiltToMotor(double reported) const {
  return (reported - options_.tilt_encoder_offset_deg) / options_.tilt_encoder_scale;
}
double MockPtz::PanToReported(double motor) const { return motor * options_.pan_encoder_scale; }
double MockPtz::TiltToReported(double motor) const {
  return motor * options_.tilt_encoder_scale + options_.tilt_encoder_offset_deg;
}

void MockPtz::Close() {
  std::lock_guard lock(mutex_);
  open_ = false;
}

bool MockPtz::IsOpen() const {
  std::lock_guard lock(mutex_);
  return open_;
}

PtzCapabilities MockPtz::Capabilities() const {
  PtzCapabilities c;
  c.has_zoom = true;
  c.pan_deg = options_.pan_range_deg;
  c.tilt_deg = options_.tilt_range_deg;
  c.zoom_raw = {0.0, options_.zoom_raw_max};
  c.max_pan_speed_dps = options_.max_speed_dps;
  c.max_tilt_speed_dps = options_.max_speed_dps;
  c.pan_step_deg = options_.step_deg;
  c.tilt_step_deg = options_.step_deg;
  return c;
}

void MockPtz::StepAxis(Axis& a, double dt, double vmax, double amax, AxisRange range) {
  // Velocity target: toward the target with the largest speed that can still brake in time, or
  // the continuous speed. Integrated in small sub-steps so that long gaps between calls stay exact
  // enough (the error is below the reporting step).
  double t = dt;
  while (t > 0.0) {
    const double h = std::min(t, 0.002);
    t -= h;
    double v_goal;
    if (a.seeking) {
      const double d = a.target - a.pos;
      if (std::abs(d) < kEpsDeg && std::abs(a.vel) < amax * h) {
        a.pos = a.target;
        a.vel = 0.0;
        a.seeking = false;
        continue;
      }
      const double v_brake = std::sqrt(2.0 * amax * std::abs(d));
      v_goal = std::copysign(std::min(vmax, v_brake), d);
    } else {
      v_goal = a.cont_speed;
    }
    const double dv = std::clamp(v_goal - a.vel, -amax * h, amax * h);
    a.vel += dv;
    double next = a.pos + a.vel * h;
    if (a.seeking && ((a.vel > 0 && next > a.target) || (a.vel < 0 && next < a.target))) {
      next = a.target;
      a.vel = 0.0;
      a.seeking = false;
    }
    // Mechanical end stops.
    if (next < range.min || next > range.max) {
      next = std::clamp(next, range.min, range.max);
      a.vel = 0.0;
      a.cont_speed = 0.0;
      a.seeking = false;
    }
    a.pos = next;
  }
}

void MockPtz::TakeUpPlay(Axis& a, double play) {
  // The output lies within [motor, motor + play]: pushed from below while the motor rises, from
  // above (play later) once it has reversed and crossed the gap.
  a.output = std::clamp(a.output, a.pos, a.pos + play);
}

void MockPtz::Advance() {
  const int64_t now = clock_->NowNs();
  if (now <= last_ns_) return;
  const double pan_play = options_.backlash_deg / std::abs(options_.pan_encoder_scale);
  const double tilt_play = options_.backlash_deg / std::abs(options_.tilt_encoder_scale);
  const bool keep_history = options_.position_latency_ms > 0.0;
  if (!MovingLocked()) {
    last_ns_ = now;
    if (keep_history) history_.push_back({now, pan_.pos, tilt_.pos, zoom_.pos});
  } else {
    // Common sub-steps for all axes, so that the report's history has the motion's resolution.
    const double v = options_.max_speed_dps * speed_scale_;
    constexpr int64_t kStepNs = 2000000;
    while (last_ns_ < now) {
      const int64_t step_ns = std::min(kStepNs, now - last_ns_);
      const double h = step_ns * 1e-9;
      last_ns_ += step_ns;
      StepAxis(pan_, h, v, options_.acceleration_dps2, options_.pan_range_deg);
      StepAxis(tilt_, h, v, options_.acceleration_dps2, options_.tilt_range_deg);
      StepAxis(zoom_, h, options_.zoom_speed_per_s, 8.0 * options_.zoom_speed_per_s, {0.0, 1.0});
      TakeUpPlay(pan_, pan_play);
      TakeUpPlay(tilt_, tilt_play);
      if (keep_history) history_.push_back({last_ns_, pan_.pos, tilt_.pos, zoom_.pos});
    }
  }
  if (keep_history) {
    // Keep one sample at or before now - latency, and everything after it.
    const int64_t horizon = now - static_cast<int64_t>(options_.position_latency_ms * 1e6);
    while (history_.size() >= 2 && history_[1].t_ns <= horizon) history_.pop_front();
  }
}

MockPtz::Sample MockPtz::ReportedMotorLocked() const {
  Sample now{last_ns_, pan_.pos, tilt_.pos, zoom_.pos};
  if (options_.position_latency_ms <= 0.0 || history_.empty()) return now;
  const int64_t t = last_ns_ - static_cast<int64_t>(options_.position_latency_ms * 1e6);
  if (t <= history_.front().t_ns) return history_.front();  // still before anything moved
  for (size_t i = 1; i < history_.size(); ++i) {
    const Sample& a = history_[i - 1];
    const Sample& b = history_[i];
    if (b.t_ns < t) continue;
    const double w = b.t_ns > a.t_ns ? static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns) : 1.0;
    return {t, a.pan + w * (b.pan - a.pan), a.tilt + w * (b.tilt - a.tilt), a.zoom + w * (b.zoom - a.zoom)};
  }
  return now;
}

bool MockPtz::MovingLocked() const {
  auto moving = [](const Axis& a) { return a.seeking || std::abs(a.vel) > 0.0 || a.cont_speed != 0.0; };
  return moving(pan_) || moving(tilt_) || moving(zoom_);
}

Result<void> MockPtz::MoveAbsolute(const AbsoluteMove& move) {
  std::lock_guard lock(mutex_);
  if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
  if (!(move.speed > 0.0 && move.speed <= 1.0)) return MakeError(Errc::kInvalidArgument, "speed must be in (0, 1]");
  // The head is commanded in reported (encoder) units, like real hardware.
  if (move.pan_deg) {
    if (auto r = CheckFinite(*move.pan_deg, "pan"); !r) return r;
    const double t = PanToMotor(*move.pan_deg);
    if (!options_.pan_range_deg.Contains(t)) return MakeError(Errc::kInvalidArgument, "pan beyond the mechanical range");
  }
  if (move.tilt_deg) {
    if (auto r = CheckFinite(*move.tilt_deg, "tilt"); !r) return r;
    const double t = TiltToMotor(*move.tilt_deg);
    if (!options_.tilt_range_deg.Contains(t)) return MakeError(Errc::kInvalidArgument, "tilt beyond the mechanical range");
  }
  std::optional<double> zoom = move.zoom;
  if (move.zoom_raw) {
    if (auto r = CheckFinite(*move.zoom_raw, "zoom_raw"); !r) return r;
    zoom = *move.zoom_raw / options_.zoom_raw_max;
  }
  if (zoom) {
    if (auto r = CheckFinite(*zoom, "zoom"); !r) return r;
    if (*zoom < 0.0 || *zoom > 1.0) return MakeError(Errc::kInvalidArgument, "zoom outside [0, 1]");
  }
  Advance();
  speed_scale_ = move.speed;
  if (move.pan_deg) {
    pan_.target = PanToMotor(*move.pan_deg);
    pan_.seeking = true;
    pan_.cont_speed = 0.0;
  }
  if (move.tilt_deg) {
    tilt_.target = TiltToMotor(*move.tilt_deg);
    tilt_.seeking = true;
    tilt_.cont_speed = 0.0;
  }
  if (zoom) {
    zoom_.target = *zoom;
    zoom_.seeking = true;
    zoom_.cont_speed = 0.0;
  }
  ++commands_;
  return {};
}

Result<void> MockPtz::MoveRelative(const RelativeMove& move) {
  AbsoluteMove a;
  {
    std::lock_guard lock(mutex_);
    if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
    Advance();
    // Relative to where the head's controller knows its motors are (no report latency).
    a.pan_deg = PanToReported(pan_.pos) + move.pan_deg;
    a.tilt_deg = TiltToReported(tilt_.pos) + move.tilt_deg;
    if (move.zoom != 0.0) a.zoom = zoom_.pos + move.zoom;
    a.speed = move.speed;
  }
  return MoveAbsolute(a);
}

Result<void> MockPtz::MoveContinuous(const ContinuousMove& move) {
  std::lock_guard lock(mutex_);
  if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "speeds must be in [-1, 1]");
  Advance();
  speed_scale_ = 1.0;
  pan_.seeking = tilt_.seeking = zoom_.seeking = false;
  pan_.cont_speed = move.pan_speed * options_.max_speed_dps;
  tilt_.cont_speed = move.tilt_speed * options_.max_speed_dps;
  zoom_.cont_speed = move.zoom_speed * options_.zoom_speed_per_s;
  ++commands_;
  return {};
}

Result<void> MockPtz::Stop() {
  std::lock_guard lock(mutex_);
  if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
  Advance();
  for (Axis* a : {&pan_, &tilt_, &zoom_}) {
    a->seeking = false;
    a->cont_speed = 0.0;
  }
  ++commands_;
  return {};
}

Result<void> MockPtz::Home() {
  AbsoluteMove a;
  a.pan_deg = 0.0;
  a.tilt_deg = 0.0;
  return MoveAbsolute(a);
}

Result<PtzPosition> MockPtz::Position() {
  std::lock_guard lock(mutex_);
  if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
  Advance();
  auto quantise = [this](double v) { return std::round(v / options_.step_deg) * options_.step_deg; };
  const Sample reported = ReportedMotorLocked();
  PtzPosition p;
  p.pan_deg = quantise(PanToReported(reported.pan));
  p.tilt_deg = quantise(TiltToReported(reported.tilt));
  p.zoom = reported.zoom;
  p.zoom_raw = std::round(reported.zoom * options_.zoom_raw_max);
  p.moving = MovingLocked();  // the true motion, not the lagging report
  return p;
}

Result<void> MockPtz::WaitIdle(int timeout_ms) {
  const int64_t deadline = clock_->NowNs() + static_cast<int64_t>(timeout_ms) * 1000000;
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (!open_) return MakeError(Errc::kNotOpen, "mock head is not open");
      Advance();
      if (!MovingLocked()) return {};
    }
    const int64_t now = clock_->NowNs();
    if (now >= deadline) return MakeError(Errc::kTimeout, "head still moving after " + std::to_string(timeout_ms) + " ms");
    clock_->SleepForNs(std::min<int64_t>(deadline - now, 5000000));
  }
}

MockPose MockPtz::TruePose() {
  std::lock_guard lock(mutex_);
  Advance();
  return {pan_.output, tilt_.output, zoom_.pos};
}

int MockPtz::commands_accepted() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

}  // namespace ptzcal::drivers
