// SoftLimitedPtz: a PtzDriver decorator enforcing soft limits from configuration, so the rule
// "nothing outside the limits is ever sent" is written once for every driver.
// An absolute move with any axis outside its limit is refused with kOutOfLimits and no call
// reaches the wrapped driver. A relative move is turned into the absolute target it means (read
// from the head's reported position) and checked the same way, so only the position query goes
// out. A continuous move towards a limit that is already reached is refused; otherwise it is
// started and then stopped at the limit: Service() (called by the owner's loop, and by Position()
// and WaitIdle()) reads the reported position and sends Stop when the axis will cross the limit
// within lookahead_ms (plus the last gap between two checks, so a slow poll stops earlier) at its
// commanded speed, or, on a head that reports nothing, once max_continuous_ms have passed.
#pragma once

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "drivers/ptz_driver.h"

namespace ptzcal::drivers {

struct SoftLimits {
  std::optional<AxisRange> pan_deg;
  std::optional<AxisRange> tilt_deg;
  std::optional<AxisRange> zoom;      // normalised 0..1
  int max_continuous_ms = 0;          // > 0: a continuous move is stopped after this long (required
                                      // for limited axes on heads that report no position)
  int lookahead_ms = 100;             // stop this early, at the commanded speed
  int service_period_ms = 20;         // WaitIdle's polling period while a continuous move runs
};

// Checks the limits themselves (finite, min <= max, zoom within [0, 1]).
Result<void> ValidateSoftLimits(const SoftLimits& limits);

class SoftLimitedPtz final : public PtzDriver {
 public:
  SoftLimitedPtz(std::unique_ptr<PtzDriver> inner, SoftLimits limits);

  std::string Name() const override;
  Result<void> Open() override;
  void Close() override { inner_->Close(); }
  bool IsOpen() const override { return inner_->IsOpen(); }
  PtzCapabilities Capabilities() const override;  // ranges narrowed to the limits
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  // Stops a running continuous move at a limit (see the header comment). Returns true when it
  // sent the stop.
  Result<bool> Service();

  PtzDriver& inner() { return *inner_; }
  const SoftLimits& limits() const { return limits_; }
  bool continuous_active() const { return continuous_.has_value(); }

 private:
  Result<void> Check(const AbsoluteMove& move) const;
  Result<bool> ServiceWith(const std::optional<PtzPosition>& position);

  std::unique_ptr<PtzDriver> inner_;
  SoftLimits limits_;
  struct Continuous {
    ContinuousMove move;
    std::chrono::steady_clock::time_point started;
    std::chrono::steady_clock::time_point last_service;
  };
  std::optional<Continuous> continuous_;
};

}  // namespace ptzcal::drivers
