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
#pragma once

#include <cstdint>
#include <optional>

#include "daemon/core/config.h"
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

}  // namespace ptzcal::daemon
