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
  return {};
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

void MockPtz::Advance() {
  const int64_t now = clock_->NowNs();
  const double dt = (now - last_ns_) * 1e-9;
  last_ns_ = now;
  if (dt <= 0.0) return;
  const double v = options_.max_speed_dps * speed_scale_;
  StepAxis(pan_, dt, v, options_.acceleration_dps2, options_.pan_range_deg);
  StepAxis(tilt_, dt, v, options_.acceleration_dps2, options_.tilt_range_deg);
  StepAxis(zoom_, dt, options_.zoom_speed_per_s, 8.0 * options_.zoom_speed_per_s, {0.0, 1.0});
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
    const double t = *move.pan_deg / options_.pan_encoder_scale;
    if (!options_.pan_range_deg.Contains(t)) return MakeError(Errc::kInvalidArgument, "pan beyond the mechanical range");
  }
  if (move.tilt_deg) {
    if (auto r = CheckFinite(*move.tilt_deg, "tilt"); !r) return r;
    const double t = *move.tilt_deg / options_.tilt_encoder_scale;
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
    pan_.target = *move.pan_deg / options_.pan_encoder_scale;
    pan_.seeking = true;
    pan_.cont_speed = 0.0;
  }
  if (move.tilt_deg) {
    tilt_.target = *move.tilt_deg / options_.tilt_encoder_scale;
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
    const double pan_rep = pan_.pos * options_.pan_encoder_scale;
    const double tilt_rep = tilt_.pos * options_.tilt_encoder_scale;
    a.pan_deg = pan_rep + move.pan_deg;
    a.tilt_deg = tilt_rep + move.tilt_deg;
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
  PtzPosition p;
  p.pan_deg = quantise(pan_.pos * options_.pan_encoder_scale);
  p.tilt_deg = quantise(tilt_.pos * options_.tilt_encoder_scale);
  p.zoom = zoom_.pos;
  p.zoom_raw = std::round(zoom_.pos * options_.zoom_raw_max);
  p.moving = MovingLocked();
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
  return {pan_.pos, tilt_.pos, zoom_.pos};
}

int MockPtz::commands_accepted() const {
  std::lock_guard lock(mutex_);
  return commands_;
}

}  // namespace ptzcal::drivers
