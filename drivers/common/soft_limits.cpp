#include "drivers/common/soft_limits.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>
#include <utility>

namespace ptzcal::drivers {
namespace {

bool ValidRange(const std::optional<AxisRange>& r) {
  return !r || (std::isfinite(r->min) && std::isfinite(r->max) && r->min <= r->max);
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

Result<void> CheckAxis(const char* axis, const std::optional<AxisRange>& lim, std::optional<double> v) {
  if (!v) return {};
  if (!std::isfinite(*v)) return MakeError(Errc::kInvalidArgument, std::string(axis) + " is not finite");
  if (lim && !lim->Contains(*v))
    return MakeError(Errc::kOutOfLimits, std::string(axis) + " " + Num(*v) + " outside soft limits [" + Num(lim->min) +
                                             ", " + Num(lim->max) + "]: nothing sent");
  return {};
}

AxisRange Narrow(AxisRange hw, const std::optional<AxisRange>& lim) {
  if (!lim) return hw;
  return {std::max(hw.min, lim->min), std::min(hw.max, lim->max)};
}

}  // namespace

Result<void> ValidateSoftLimits(const SoftLimits& l) {
  if (!ValidRange(l.pan_deg) || !ValidRange(l.tilt_deg) || !ValidRange(l.zoom))
    return MakeError(Errc::kInvalidArgument, "soft limits must be finite with min <= max");
  if (l.zoom && (l.zoom->min < 0.0 || l.zoom->max > 1.0))
    return MakeError(Errc::kInvalidArgument, "zoom soft limits are normalised, within [0, 1]");
  if (l.max_continuous_ms < 0 || l.lookahead_ms < 0 || l.service_period_ms < 1)
    return MakeError(Errc::kInvalidArgument, "soft limit times must be non-negative");
  return {};
}

SoftLimitedPtz::SoftLimitedPtz(std::unique_ptr<PtzDriver> inner, SoftLimits limits)
    : inner_(std::move(inner)), limits_(std::move(limits)) {}

std::string SoftLimitedPtz::Name() const { return inner_->Name(); }

Result<void> SoftLimitedPtz::Open() {
  if (auto v = ValidateSoftLimits(limits_); !v) return v;
  return inner_->Open();
}

PtzCapabilities SoftLimitedPtz::Capabilities() const {
  PtzCapabilities c = inner_->Capabilities();
  c.pan_deg = Narrow(c.pan_deg, limits_.pan_deg);
  c.tilt_deg = Narrow(c.tilt_deg, limits_.tilt_deg);
  return c;
}

Result<void> SoftLimitedPtz::Check(const AbsoluteMove& move) const {
  if (auto r = CheckAxis("pan", limits_.pan_deg, move.pan_deg); !r) return r;
  if (auto r = CheckAxis("tilt", limits_.tilt_deg, move.tilt_deg); !r) return r;
  if (move.zoom_raw) {
    if (!std::isfinite(*move.zoom_raw)) return MakeError(Errc::kInvalidArgument, "raw zoom is not finite");
    if (!limits_.zoom) return {};
    AxisRange raw = inner_->Capabilities().zoom_raw;
    if (raw.max == raw.min) return MakeError(Errc::kOutOfLimits, "zoom limits set but the raw zoom range is unknown");
    double normalised = (*move.zoom_raw - raw.min) / (raw.max - raw.min);
    return CheckAxis("zoom", limits_.zoom, normalised);
  }
  return CheckAxis("zoom", limits_.zoom, move.zoom);
}

Result<void> SoftLimitedPtz::MoveAbsolute(const AbsoluteMove& move) {
  if (auto r = Check(move); !r) return r;
  continuous_.reset();
  return inner_->MoveAbsolute(move);
}

Result<void> SoftLimitedPtz::MoveRelative(const RelativeMove& move) {
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg) || !std::isfinite(move.zoom))
    return MakeError(Errc::kInvalidArgument, "relative move with a non-finite value");
  bool limited = (move.pan_deg != 0 && limits_.pan_deg) || (move.tilt_deg != 0 && limits_.tilt_deg) ||
                 (move.zoom != 0 && limits_.zoom);
  if (!limited) {
    continuous_.reset();
    return inner_->MoveRelative(move);
  }
  if (!inner_->Capabilities().reports_position || !inner_->Capabilities().absolute_move)
    return MakeError(Errc::kNotSupported, "a relative move under soft limits needs a head that reports its position");
  auto pos = inner_->Position();
  if (!pos) return std::unexpected(pos.error());
  AbsoluteMove a;
  a.speed = move.speed;
  if (move.pan_deg != 0) a.pan_deg = pos->pan_deg + move.pan_deg;
  if (move.tilt_deg != 0) a.tilt_deg = pos->tilt_deg + move.tilt_deg;
  if (move.zoom != 0) a.zoom = pos->zoom + move.zoom;
  return MoveAbsolute(a);
}

Result<void> SoftLimitedPtz::MoveContinuous(const ContinuousMove& move) {
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "continuous speeds must be in [-1, 1]");
  bool limited = (move.pan_speed != 0 && limits_.pan_deg) || (move.tilt_speed != 0 && limits_.tilt_deg) ||
                 (move.zoom_speed != 0 && limits_.zoom);
  if (!limited) {
    continuous_.reset();
    return inner_->MoveContinuous(move);
  }
  bool reports = inner_->Capabilities().reports_position;
  if (!reports && limits_.max_continuous_ms <= 0)
    return MakeError(Errc::kOutOfLimits, "continuous move on a head that reports no position needs max_continuous_ms");
  if (reports) {
    auto pos = inner_->Position();
    if (!pos) return std::unexpected(pos.error());
    auto outward = [](double speed, double v, const std::optional<AxisRange>& lim) {
      return lim && ((speed > 0 && v >= lim->max) || (speed < 0 && v <= lim->min));
    };
    if (outward(move.pan_speed, pos->pan_deg, limits_.pan_deg) || outward(move.tilt_speed, pos->tilt_deg, limits_.tilt_deg) ||
        outward(move.zoom_speed, pos->zoom, limits_.zoom))
      return MakeError(Errc::kOutOfLimits, "continuous move towards a soft limit already reached: nothing sent");
  }
  auto r = inner_->MoveContinuous(move);
  if (r) continuous_ = Continuous{move, std::chrono::steady_clock::now(), std::chrono::steady_clock::now()};
  return r;
}

Result<void> SoftLimitedPtz::Stop() {
  continuous_.reset();
  return inner_->Stop();
}

Result<void> SoftLimitedPtz::Home() {
  AbsoluteMove home;
  home.pan_deg = 0.0;
  home.tilt_deg = 0.0;
  if (auto r = Check(home); !r) return r;
  continuous_.reset();
  return inner_->Home();
}

Result<bool> SoftLimitedPtz::ServiceWith(const std::optional<PtzPosition>& pos) {
  if (!continuous_) return false;
  const auto& mv = continuous_->move;
  auto elapsed = std::chrono::steady_clock::now() - continuous_->started;
  bool stop = false;
  if (limits_.max_continuous_ms > 0 && elapsed >= std::chrono::milliseconds(limits_.max_continuous_ms)) stop = true;
  auto now = std::chrono::steady_clock::now();
  // The next check may come as late as the last gap between checks (a loaded machine, a slow
  // link): look that much further ahead, so a slow poll stops the head earlier, not later.
  double gap_s = std::chrono::duration<double>(now - continuous_->last_service).count();
  continuous_->last_service = now;
  if (pos) {
    PtzCapabilities caps = inner_->Capabilities();
    double ahead_s = limits_.lookahead_ms / 1000.0 + gap_s;
    auto crosses = [&](double speed, double v, double max_dps, const std::optional<AxisRange>& lim) {
      if (!lim || speed == 0) return false;
      double next = v + speed * max_dps * ahead_s;
      return (speed > 0 && next >= lim->max) || (speed < 0 && next <= lim->min);
    };
    stop = stop || crosses(mv.pan_speed, pos->pan_deg, caps.max_pan_speed_dps, limits_.pan_deg) ||
           crosses(mv.tilt_speed, pos->tilt_deg, caps.max_tilt_speed_dps, limits_.tilt_deg) ||
           crosses(mv.zoom_speed, pos->zoom, 0.0, limits_.zoom);
  }
  if (!stop) return false;
  continuous_.reset();
  if (auto r = inner_->Stop(); !r) return std::unexpected(r.error());
  return true;
}

Result<bool> SoftLimitedPtz::Service() {
  if (!continuous_) return false;
  std::optional<PtzPosition> pos;
  if (inner_->Capabilities().reports_position) {
    auto p = inner_->Position();
    if (!p) return std::unexpected(p.error());
    pos = *p;
  }
  return ServiceWith(pos);
}

Result<PtzPosition> SoftLimitedPtz::Position() {
  auto p = inner_->Position();
  if (!p) return p;
  if (continuous_) {
    auto s = ServiceWith(*p);
    if (!s) return std::unexpected(s.error());
  }
  return p;
}

Result<void> SoftLimitedPtz::WaitIdle(int timeout_ms) {
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (continuous_) {
    auto s = Service();
    if (!s) return std::unexpected(s.error());
    if (*s) break;
    if (std::chrono::steady_clock::now() + std::chrono::milliseconds(limits_.service_period_ms) > deadline)
      return MakeError(Errc::kTimeout, "continuous move still running at the deadline");
    std::this_thread::sleep_for(std::chrono::milliseconds(limits_.service_period_ms));  // the poll period
  }
  int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
  return inner_->WaitIdle(std::max(0, left));
}

}  // namespace ptzcal::drivers
