// MockPtz: the simulated pan-tilt-zoom head that ptzcald drives when no hardware is configured,
// and that hardware-in-the-loop tests run against. A motion model (maximum speed, acceleration)
// on an injectable clock, a zoom axis with a raw position range, and a hidden encoder error:
// the head *reports* true_angle * encoder_scale, as a real head with a mis-set gear ratio would,
// so that calibration with angle priors has something real to find.
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "drivers/common/clock.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::drivers {

struct MockPtzOptions {
  AxisRange pan_range_deg{-170.0, 170.0};   // mechanical range
  AxisRange tilt_range_deg{-30.0, 90.0};
  double max_speed_dps = 120.0;
  double acceleration_dps2 = 400.0;
  double zoom_speed_per_s = 1.0;            // normalised zoom per second
  double zoom_raw_max = 16384.0;            // raw zoom positions 0 .. zoom_raw_max
  double pan_encoder_scale = 1.0;           // reported = true * scale
  double tilt_encoder_scale = 1.0;
  double step_deg = 0.01;                   // reported positions are quantised to this
};

// The true pose of the head, for the synthetic frame source that renders what it points at.
struct MockPose {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  double zoom = 0.0;  // normalised
};

class MockPtz final : public PtzDriver {
 public:
  explicit MockPtz(MockPtzOptions options, Clock* clock = &MonotonicClock());

  std::string Name() const override { return "mock"; }
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override;
  PtzCapabilities Capabilities() const override;

  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  // Thread-safe: the frame source reads it from the capture path.
  MockPose TruePose();
  // Number of motion commands accepted (tests check that refused moves never reach the head).
  int commands_accepted() const;

 private:
  struct Axis {
    double pos = 0.0;
    double vel = 0.0;
    double target = 0.0;
    bool seeking = false;     // moving to target
    double cont_speed = 0.0;  // continuous mode velocity target (deg/s), when !seeking
  };
  void Advance();  // integrates the motion model up to now
  static void StepAxis(Axis& a, double dt, double vmax, double amax, AxisRange range);
  bool MovingLocked() const;

  MockPtzOptions options_;
  Clock* clock_;
  mutable std::mutex mutex_;
  bool open_ = false;
  Axis pan_, tilt_, zoom_;
  double speed_scale_ = 1.0;
  int64_t last_ns_ = 0;
  int commands_ = 0;
};

}  // namespace ptzcal::drivers
