// PtzDriver: the one interface every pan-tilt-zoom driver implements (Pelco-D, VISCA, VISCA over
// IP, UVC, CiA 402, the mock head), in the manner of gpsd's gps_type_t method table. The daemon
// and the CLI only ever talk to this interface.
//
// Angles are degrees in the project's convention (calib/core/rotation.h: pan positive to the
// right, tilt positive up); drivers convert to their hardware's units and signs at this boundary,
// with per-model tables. Zoom is normalised (0 = wide, 1 = tele) and also available as the raw
// hardware position, which is what a zoom model is fitted against.
//
// Implementations need not be thread-safe: one owner calls them (the daemon's event loop, or a
// worker while it holds the device). Constructors do not touch the device; Open() does.
// Soft limits are enforced by SoftLimitedPtz (drivers/common/soft_limits.h), a decorator that wraps any
// driver, so that the rule "nothing outside the limits is ever sent" is written once.
#pragma once

#include <optional>
#include <string>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers {

struct AxisRange {
  double min = 0.0;
  double max = 0.0;
  bool Contains(double v) const { return v >= min && v <= max; }
};

struct PtzCapabilities {
  bool has_pan = true;
  bool has_tilt = true;
  bool has_zoom = false;
  bool absolute_move = true;
  bool relative_move = true;
  bool continuous_move = true;
  bool reports_position = true;  // false: position is dead-reckoned from the commands sent
  AxisRange pan_deg{-180.0, 180.0};
  AxisRange tilt_deg{-90.0, 90.0};
  AxisRange zoom_raw{0.0, 0.0};      // the hardware's raw zoom positions (wide .. tele)
  double max_pan_speed_dps = 0.0;    // degrees per second at the highest speed
  double max_tilt_speed_dps = 0.0;
  double pan_step_deg = 0.0;         // one encoder step (resolution); 0 when unknown
  double tilt_step_deg = 0.0;
};

struct PtzPosition {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double zoom = 0.0;      // normalised, 0 = wide, 1 = tele
  double zoom_raw = 0.0;  // raw hardware position
  bool moving = false;
};

// An absolute target; an axis left empty is not moved. Zoom may be given normalised or raw (raw
// wins when both are set).
struct AbsoluteMove {
  std::optional<double> pan_deg;
  std::optional<double> tilt_deg;
  std::optional<double> zoom;
  std::optional<double> zoom_raw;
  double speed = 1.0;  // fraction of the maximum speed, (0, 1]
};

struct RelativeMove {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double zoom = 0.0;  // normalised delta
  double speed = 1.0;
};

// Continuous motion; each speed is a signed fraction of the axis maximum in [-1, 1], 0 = hold.
struct ContinuousMove {
  double pan_speed = 0.0;
  double tilt_speed = 0.0;
  double zoom_speed = 0.0;
};

class PtzDriver {
 public:
  virtual ~PtzDriver() = default;

  // A short name for logs and status: "visca[/dev/ttyUSB0#1]".
  virtual std::string Name() const = 0;

  virtual Result<void> Open() = 0;
  virtual void Close() = 0;
  virtual bool IsOpen() const = 0;

  virtual PtzCapabilities Capabilities() const = 0;

  virtual Result<void> MoveAbsolute(const AbsoluteMove& move) = 0;
  virtual Result<void> MoveRelative(const RelativeMove& move) = 0;
  virtual Result<void> MoveContinuous(const ContinuousMove& move) = 0;
  virtual Result<void> Stop() = 0;
  virtual Result<void> Home() = 0;

  // The position the hardware reports (or dead-reckons, see PtzCapabilities::reports_position).
  virtual Result<PtzPosition> Position() = 0;

  // Returns once the hardware reports that every axis has stopped, observing it (completion
  // messages, status polling), never by sleeping a guessed time. kTimeout after timeout_ms.
  virtual Result<void> WaitIdle(int timeout_ms) = 0;
};

}  // namespace ptzcal::drivers
