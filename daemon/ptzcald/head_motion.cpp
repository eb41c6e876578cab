#include "daemon/ptzcald/head_motion.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

namespace ptzcal::daemon {

ApproachOptions ApproachOptionsFrom(const RecalibrationSection& plan, const LimitsSection& limits) {
  return {plan.approach_deg, {limits.pan_min_deg, limits.pan_max_deg}, {limits.tilt_min_deg, limits.tilt_max_deg}};
}

std::optional<drivers::AbsoluteMove> PrePosition(const drivers::PtzPosition& current, const drivers::AbsoluteMove& target,
                                                 const ApproachOptions& o) {
  if (!(o.approach_deg > 0.0)) return std::nullopt;
  drivers::AbsoluteMove pre;
  pre.speed = target.speed;
  bool any = false;
  // 1e-9: a head already exactly approach_deg below counts as below.
  auto axis = [&](const std::optional<double>& t, double now, const drivers::AxisRange& lim, std::optional<double>* out) {
    if (!t) return;
    if (now <= *t - o.approach_deg + 1e-9) return;  // the move itself ends increasing by enough
    const double p = std::max(*t - o.approach_deg, lim.min);
    if (!(p < *t)) return;  // the target sits on the lower limit: nothing below it to come from
    *out = p;
    any = true;
  };
  axis(target.pan_deg, current.pan_deg, o.pan_limits_deg, &pre.pan_deg);
  axis(target.tilt_deg, current.tilt_deg, o.tilt_limits_deg, &pre.tilt_deg);
  if (!any) return std::nullopt;
  return pre;
}

drivers::Result<void> MoveApproachingFromBelow(drivers::PtzDriver& ptz, const drivers::AbsoluteMove& target,
                                               const ApproachOptions& options, int timeout_ms) {
  auto check = [&](const std::optional<double>& v, const drivers::AxisRange& lim, const char* axis) -> drivers::Result<void> {
    if (v && !(*v >= lim.min && *v <= lim.max))
      return drivers::MakeError(drivers::Errc::kOutOfLimits, std::string(axis) + " target outside the soft limits");
    return {};
  };
  if (auto r = check(target.pan_deg, options.pan_limits_deg, "pan"); !r) return r;
  if (auto r = check(target.tilt_deg, options.tilt_limits_deg, "tilt"); !r) return r;
  auto now = ptz.Position();
  if (!now) return std::unexpected(now.error());
  if (auto pre = PrePosition(*now, target, options)) {
    if (auto r = ptz.MoveAbsolute(*pre); !r) return r;
    // In slices, until the deadline: a driver's WaitIdle may come back early with kTimeout.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      auto r = ptz.WaitIdle(std::min(timeout_ms, 100));
      if (r) break;
      if (r.error().code != drivers::Errc::kTimeout || std::chrono::steady_clock::now() >= deadline) return r;
    }
  }
  return ptz.MoveAbsolute(target);
}

SettleTracker::SettleTracker(int interval_ms, double pan_step_deg, double tilt_step_deg)
    : interval_ms_(interval_ms),
      pan_tol_deg_(pan_step_deg > 0 ? 0.5 * pan_step_deg : 1e-6),
      tilt_tol_deg_(tilt_step_deg > 0 ? 0.5 * tilt_step_deg : 1e-6) {}

void SettleTracker::Update(const drivers::PtzPosition& p, int64_t now_ms) {
  latest_ = p;
  const bool same = anchor_ && !p.moving && !anchor_->moving && std::abs(p.pan_deg - anchor_->pan_deg) <= pan_tol_deg_ &&
                    std::abs(p.tilt_deg - anchor_->tilt_deg) <= tilt_tol_deg_ &&
                    std::abs(p.zoom_raw - anchor_->zoom_raw) <= 0.5;
  if (!same) {
    since_ms_ = now_ms;
    settled_ = !p.moving && interval_ms_ <= 0;
  } else {
    settled_ = now_ms - since_ms_ >= interval_ms_;
  }
  // Compared with the first reading of the still period, so a slow creep cannot hide in the
  // tolerance step by step.
  if (!same) anchor_ = p;
}

drivers::Result<drivers::Frame> GrabFrameTakenAfter(drivers::FrameSource& frames, int64_t not_before_ns, int timeout_ms) {
  for (int k = 0; k < kMaxGrabsForAFreshFrame; ++k) {
    auto frame = frames.Grab(timeout_ms);
    if (!frame || frame->timestamp_ns >= not_before_ns) return frame;
  }
  return drivers::MakeError(drivers::Errc::kTimeout, std::to_string(kMaxGrabsForAFreshFrame) +
                                                         " frames in a row were taken before the head had settled "
                                                         "(their timestamps precede it)");
}

}  // namespace ptzcal::daemon
