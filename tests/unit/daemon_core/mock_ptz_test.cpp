#include "drivers/mock/mock_ptz.h"

#include <gtest/gtest.h>

#include <cmath>

namespace ptzcal::drivers {
namespace {

TEST(MockPtz, AbsoluteMoveTakesTheTimeTheMotionModelNeeds) {
  FakeClock clock;
  MockPtzOptions o;
  o.max_speed_dps = 100.0;
  o.acceleration_dps2 = 1000.0;
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  AbsoluteMove m;
  m.pan_deg = 50.0;
  ASSERT_TRUE(head.MoveAbsolute(m));
  clock.Advance(100000000);  // 0.1 s: accelerating (0.1 s to full speed), ~5 deg covered
  auto p = head.Position();
  ASSERT_TRUE(p);
  EXPECT_TRUE(p->moving);
  EXPECT_NEAR(p->pan_deg, 5.0, 0.3);
  ASSERT_TRUE(head.WaitIdle(5000));
  // Trapezoid: 0.1 s up, 0.1 s down, 40 deg at 100 deg/s in between: 0.6 s in all.
  EXPECT_NEAR(clock.NowNs() * 1e-9, 0.6, 0.02);
  p = head.Position();
  EXPECT_FALSE(p->moving);
  EXPECT_NEAR(p->pan_deg, 50.0, o.step_deg);
}

TEST(MockPtz, ReportsThroughTheEncoderScale) {
  FakeClock clock;
  MockPtzOptions o;
  o.pan_encoder_scale = 1.02;
  MockPtz head(o, &clock);
  ASSERT_TRUE(head.Open());
  AbsoluteMove m;
  m.pan_deg = 30.6;  // reported units
  ASSERT_TRUE(head.MoveAbsolute(m));
  ASSERT_TRUE(head.WaitIdle(10000));
  EXPECT_NEAR(head.TruePose().pan_deg, 30.0, 1e-9);
  EXPECT_NEAR(head.Position()->pan_deg, 30.6, o.step_deg);
}

TEST(MockPtz, WaitIdleTimesOutWhileMoving) {
  FakeClock clock;
  MockPtz head({}, &clock);
  ASSERT_TRUE(head.Open());
  ASSERT_TRUE(head.MoveContinuous({0.5, 0.0, 0.0}));
  auto r = head.WaitIdle(200);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  ASSERT_TRUE(head.Stop());
  EXPECT_TRUE(head.WaitIdle(2000));
}

TEST(MockPtz, RefusesNonsense) {
  FakeClock clock;
  MockPtz head({}, &clock);
  AbsoluteMove m;
  m.pan_deg = 1.0;
  EXPECT_EQ(head.MoveAbsolute(m).error().code, Errc::kNotOpen);
  ASSERT_TRUE(head.Open());
  m.pan_deg = std::nan("");
  EXPECT_EQ(head.MoveAbsolute(m).error().code, Errc::kInvalidArgument);
  m.pan_deg = 1000.0;
  EXPECT_EQ(head.MoveAbsolute(m).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(head.commands_accepted(), 0);
}

}  // namespace
}  // namespace ptzcal::drivers
