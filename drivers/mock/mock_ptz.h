// MockPtz: the simulated pan-tilt-zoom head that ptzcald drives when no hardware is configured,
// and that hardware-in-the-loop tests run against. A motion model (maximum speed, acceleration)
// on an injectable clock, a zoom axis with a raw position range, and the faults of a real head's
// drive train, so that calibration and pointing have something real to find:
//  - encoder error: the head reports scale x motor + offset on each axis (a mis-set gear ratio,
//    a tilt index error; pan has no offset, since the base frame's zero pan is the encoder's);
//  - latency: while moving, the reported position is the one of position_latency_ms ago; the
//    moving flag follows the true motion, so it clears before the report has caught up;
//  - backlash: the encoder reads the motor side of a gear with backlash_deg of play. After a
//    reversal on an axis, the output stays still for the first backlash_deg of reported motion.
//    At start the play is taken up as if the axis had last moved toward increasing angles, so a
//    target approached from below is reached with output = motor.
// The head's mounting geometry (collimation, trunnion, camera roll) belongs to the camera it
// carries, drivers/mock/synthetic_frame_source.h.
#pragma once

#include <deque>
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
  double pan_encoder_scale = 1.0;           // reported = motor * scale (+ offset on tilt)
  double tilt_encoder_scale = 1.0;
  double tilt_encoder_offset_deg = 0.0;
  double position_latency_ms = 0.0;         // the report lags the truth by this while moving
  double backlash_deg = 0.0;                // play between motor and output, in reported degrees
  double step_deg = 0.01;                   // reported positions are quantised to this
};

// The true pose of the head (the output side of the pan and tilt axes), for the synthetic frame
// source that renders what it points at.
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
    double pos = 0.0;     // motor side, true degrees
    double output = 0.0;  // load side (what the camera sees): within [pos, pos + play]
    double vel = 0.0;
    double target = 0.0;
    bool seeking = false;     // moving to target
    double cont_speed = 0.0;  // continuous mode velocity target (deg/s), when !seeking
  };
  // Motor positions at one instant, for the latency of the report.
  struct Sample {
    int64_t t_ns;
    double pan, tilt, zoom;
  };
  void Advance();  // integrates the motion model up to now
  static void StepAxis(Axis& a, double dt, double vmax, double amax, AxisRange range);
  static void TakeUpPlay(Axis& a, double play);
  bool MovingLocked() const;
  Sample ReportedMotorLocked() const;  // the motor positions the report shows now
  double PanToMotor(double reported) const;
  double TiltToMotor(double reported) const;
  double PanToReported(double motor) const;
  double TiltToReported(double motor) const;

  MockPtzOptions options_;
  Clock* clock_;
  mutable std::mutex mutex_;
  bool open_ = false;
  Axis pan_, tilt_, zoom_;
  double speed_scale_ = 1.0;
  int64_t last_ns_ = 0;
  int commands_ = 0;
  std::deque<Sample> history_;  // motor positions over the last position_latency_ms
};

}  // namespace ptzcal::drivers
