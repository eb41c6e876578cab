// How ptzcald ends a move and decides that the head has settled, the same way for a recalibration
// job's poses, its return home, `move` and `center`:
//  - Approach from below. A geared head's encoder reads the motor side; after a reversal the output
//    stands still until the play is taken up. Ending every move with an increasing motion of at
//    least `approach_deg` on each axis it moves makes the output sit on the same side of the play
//    whatever the head did before, so a reported angle means one true angle. When the head is not
//    already below the target by that much, it is first pre-positioned there, inside the soft
//    limits (a target closer than approach_deg to the lower limit is approached from the limit).
//  - Settling. A head's "idle" (completion message, status bit) can come before the reported
//    position stops changing (encoders that lag the motion, mechanics that ring). A position is
//    used only once it has held still, within half an encoder step, for `settle_interval_ms`.
//  - A frame of the settled head. A frame counts only if its timestamp is at or after the moment
//    the position was found settled; older ones, queued while the head moved, are dropped.
#pragma once

#include <cstdint>
#include <optional>

#include "daemon/core/config.h"
#include "drivers/frame_source.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

struct ApproachOptions {
  double approach_deg = 0.5;
  drivers::AxisRange pan_limits_deg{-170.0, 170.0};
  drivers::AxisRange tilt_limits_deg{-30.0, 90.0};
};

ApproachOptions ApproachOptionsFrom(const RecalibrationSection& plan, const LimitsSection& limits);

// The pre-position for `target` from `current`: the axes whose final motion would not be an
// increase of at least approach_deg, placed approach_deg below their target (clamped to the lower
// limit). nullopt when no axis needs it. Zoom is never pre-positioned.
std::optional<drivers::AbsoluteMove> PrePosition(const drivers::PtzPosition& current, const drivers::AbsoluteMove& target,
                                                 const ApproachOptions& options);

// On the device thread: the pre-position (if any) and the wait for the head to reach it, bounded
// by timeout_ms, then `target` sent. Returns once the final move is accepted (not completed).
// The pre-position is never outside the limits; the target is checked by the soft-limit layer
// before anything is sent, so a refused target moves nothing.
drivers::Result<void> MoveApproachingFromBelow(drivers::PtzDriver& ptz, const drivers::AbsoluteMove& target,
                                               const ApproachOptions& options, int timeout_ms);

// Feeds reported positions with their time; Settled() once the position has held within
// tolerance, and not `moving`, for the interval. Any change restarts the interval.
class SettleTracker {
 public:
  SettleTracker(int interval_ms, double pan_step_deg, double tilt_step_deg);
  void Update(const drivers::PtzPosition& p, int64_t now_ms);
  bool Settled() const { return settled_; }
  // The latest reading fed.
  const std::optional<drivers::PtzPosition>& last() const { return latest_; }

 private:
  int interval_ms_;
  double pan_tol_deg_, tilt_tol_deg_;
  std::optional<drivers::PtzPosition> anchor_;  // first reading of the current still period
  std::optional<drivers::PtzPosition> latest_;
  int64_t since_ms_ = 0;
  bool settled_ = false;
};

// On the device thread: the first frame whose timestamp (CLOCK_MONOTONIC) is at or after
// not_before_ns, grabbing at most kMaxGrabsForAFreshFrame frames (each within timeout_ms). The
// settle rule already asks settle_interval_ms of stillness before that moment, which covers the
// exposure and a source's delivery delay up to that long; older frames (a V4L2 queue holds
// several) were taken while the head could still move. A source that captures on request (the
// mock) gives a fresh frame at once, so no frame is grabbed only to be thrown away. Errors: the
// source's own, or kTimeout when every frame grabbed was older.
inline constexpr int kMaxGrabsForAFreshFrame = 6;
drivers::Result<drivers::Frame> GrabFrameTakenAfter(drivers::FrameSource& frames, int64_t not_before_ns, int timeout_ms);

}  // namespace ptzcal::daemon
