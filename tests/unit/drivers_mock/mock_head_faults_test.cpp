// The mock head's encoder error, report latency and backlash, each on a head unlike the default
// (non-unit scales, a tilt offset, speeds and accelerations of its own).
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/mock/mock_ptz.h"

namespace ptzcal::drivers {
namespace {

MockPtzOptions FaultyHead() {
  MockPtzOptions o;
  o.max_speed_dps = 80.0;
  o.acceleration_dps2 = 600.0;
  o.pan_encoder_scale = 1.004;
  o.tilt_encoder_scale = 0.997;
  o.tilt_encoder_offset_deg = 0.7;
  o.step_deg = 0.001;
  return o;
}

Result<void> MoveTo(MockPtz& head, double pan, double tilt) {
  AbsoluteMove m;
  m.pan_deg = pan;
  m.tilt_deg = tilt;
  if (auto r = head.MoveAbsolute(m); !r) return r;
  return head.WaitIdle(60000);
}

TEST(MockHeadFaults, ReportsScaleTimesTruePlusTiltOffset) {
  FakeClock clock;
  const MockPtzOptions o = FaultyHead();
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  // At rest at the start the true tilt is 0, so the report shows the offset alone.
  EXPECT_NEAR(head.Position()->tilt_deg, 0.7, o.step_deg);
  ASSERT_TRUE(MoveTo(head, 25.0, -12.0));  // reported units
  const MockPose truth = head.TruePose();
  EXPECT_NEAR(truth.pan_deg, 25.0 / 1.004, 1e-9);
  EXPECT_NEAR(truth.tilt_deg, (-12.0 - 0.7) / 0.997, 1e-9);
  const PtzPosition p = *head.Position();
  EXPECT_NEAR(p.pan_deg, 25.0, o.step_deg);
  EXPECT_NEAR(p.tilt_deg, -12.0, o.step_deg);
  // Home is the reported zero, so the true tilt there is -offset / scale.
  ASSERT_TRUE(head.Home());
  ASSERT_TRUE(head.WaitIdle(60000));
  EXPECT_NEAR(head.TruePose().tilt_deg, -0.7 / 0.997, 1e-9);
  EXPECT_NEAR(head.TruePose().pan_deg, 0.0, 1e-9);
}

TEST(MockHeadFaults, RelativeMovesCountFromTheReportedPosition) {
  FakeClock clock;
  MockPtz head(FaultyHead(), &clock);
  ASSERT_TRUE(head.Open());
  ASSERT_TRUE(MoveTo(head, 10.0, 5.0));
  RelativeMove r;
  r.pan_deg = 2.0;
  r.tilt_deg = -1.0;
  ASSERT_TRUE(head.MoveRelative(r));
  ASSERT_TRUE(head.WaitIdle(60000));
  EXPECT_NEAR(head.TruePose().pan_deg, 12.0 / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (4.0 - 0.7) / 0.997, 1e-9);
}

// The report is the position of latency ago; the moving flag follows the true motion. A twin
// head without latency, driven identically, gives the true trajectory to compare with.
TEST(MockHeadFaults, ReportLagsTheTruthWhileMovingAndMovingClearsWithTheTruth) {
  FakeClock clock;
  MockPtzOptions o = FaultyHead();
  MockPtzOptions lagging = o;
  lagging.position_latency_ms = 150.0;
  MockPtz twin(o, &clock);
  MockPtz head(lagging, &clock);
  ASSERT_TRUE(twin.Open());
  ASSERT_TRUE(head.Open());
  AbsoluteMove m;
  m.pan_deg = 40.0;
  m.tilt_deg = 20.0;
  ASSERT_TRUE(twin.MoveAbsolute(m));
  ASSERT_TRUE(head.MoveAbsolute(m));
  // Record the twin's report (the undelayed truth in reported units) every 10 ms.
  std::vector<PtzPosition> truth;
  std::vector<PtzPosition> reported;
  for (int k = 0; k < 120; ++k) {
    truth.push_back(*twin.Position());
    reported.push_back(*head.Position());
    clock.Advance(10000000);
  }
  double max_lag_error = 0.0;
  bool saw_stopped_but_behind = false;
  for (size_t k = 15; k < truth.size(); ++k) {
    // 150 ms ago is 15 samples ago.
    max_lag_error = std::max(max_lag_error, std::abs(reported[k].pan_deg - truth[k - 15].pan_deg));
    max_lag_error = std::max(max_lag_error, std::abs(reported[k].tilt_deg - truth[k - 15].tilt_deg));
    EXPECT_EQ(reported[k].moving, truth[k].moving) << k;
    if (!reported[k].moving && std::abs(reported[k].pan_deg - 40.0) > 0.1) saw_stopped_but_behind = true;
  }
  EXPECT_LE(max_lag_error, 2.0 * o.step_deg);
  // The report was visibly behind during the motion, and still behind just after it stopped.
  EXPECT_GT(std::abs(reported[40].pan_deg - truth[40].pan_deg), 5.0);
  EXPECT_TRUE(saw_stopped_but_behind);
  // Once the latency has passed after the stop, the report is the truth again.
  EXPECT_NEAR(reported.back().pan_deg, 40.0, o.step_deg);
  EXPECT_NEAR(reported.back().tilt_deg, 20.0, o.step_deg);
  EXPECT_NEAR(head.TruePose().pan_deg, twin.TruePose().pan_deg, 1e-12);
}

TEST(MockHeadFaults, ReportBeforeAnyMotionIsTheRestPosition) {
  FakeClock clock;
  MockPtzOptions o = FaultyHead();
  o.position_latency_ms = 500.0;
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  clock.Advance(20000000);
  AbsoluteMove m;
  m.pan_deg = 30.0;
  ASSERT_TRUE(head.MoveAbsolute(m));
  clock.Advance(300000000);
  const PtzPosition p = *head.Position();
  EXPECT_TRUE(p.moving);
  EXPECT_NEAR(p.pan_deg, 0.0, o.step_deg);  // 500 ms ago the head stood at 0
}

// The encoder reads the motor; the camera sits on the output, within [motor, motor + play].
TEST(MockHeadFaults, BacklashHoldsTheOutputAfterAReversal) {
  FakeClock clock;
  MockPtzOptions o = FaultyHead();
  o.backlash_deg = 0.3;
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  // At start the play is taken up for increasing angles: rising moves lose nothing.
  ASSERT_TRUE(MoveTo(head, 10.0, 5.0));
  EXPECT_NEAR(head.TruePose().pan_deg, 10.0 / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (5.0 - 0.7) / 0.997, 1e-9);
  // Reverse by less than the play: the output does not move, the report does.
  ASSERT_TRUE(MoveTo(head, 9.8, 4.8));
  EXPECT_NEAR(head.TruePose().pan_deg, 10.0 / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (5.0 - 0.7) / 0.997, 1e-9);
  EXPECT_NEAR(head.Position()->pan_deg, 9.8, o.step_deg);
  // Further down: the output follows, lagging the first 0.3 reported degrees.
  ASSERT_TRUE(MoveTo(head, 7.0, 2.0));
  EXPECT_NEAR(head.TruePose().pan_deg, (7.0 + 0.3) / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (2.0 + 0.3 - 0.7) / 0.997, 1e-9);
  // Up again, by more than the play: the play is taken up and output = motor.
  ASSERT_TRUE(MoveTo(head, 8.0, 3.0));
  EXPECT_NEAR(head.TruePose().pan_deg, 8.0 / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (3.0 - 0.7) / 0.997, 1e-9);
}

TEST(MockHeadFaults, FirstMoveDownLosesThePlay) {
  FakeClock clock;
  MockPtzOptions o = FaultyHead();
  o.backlash_deg = 0.1;
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  ASSERT_TRUE(MoveTo(head, -4.0, 0.7 - 3.0));
  EXPECT_NEAR(head.TruePose().pan_deg, (-4.0 + 0.1) / 1.004, 1e-9);
  EXPECT_NEAR(head.TruePose().tilt_deg, (-3.0 + 0.1) / 0.997, 1e-9);
}

}  // namespace
}  // namespace ptzcal::drivers
