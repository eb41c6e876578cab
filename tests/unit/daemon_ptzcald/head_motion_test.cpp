// The approach from below and the settle test (daemon/ptzcald/head_motion.h).
#include "daemon/ptzcald/head_motion.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "drivers/common/clock.h"
#include "drivers/mock/mock_ptz.h"

namespace ptzcal::daemon {
namespace {

drivers::PtzPosition At(double pan, double tilt) {
  drivers::PtzPosition p;
  p.pan_deg = pan;
  p.tilt_deg = tilt;
  return p;
}

drivers::AbsoluteMove To(std::optional<double> pan, std::optional<double> tilt) {
  drivers::AbsoluteMove m;
  m.pan_deg = pan;
  m.tilt_deg = tilt;
  return m;
}

ApproachOptions Options() { return {0.5, {-170, 170}, {-30, 90}}; }

TEST(PrePosition, NoneWhenTheMoveAlreadyEndsIncreasingByTheApproach) {
  EXPECT_FALSE(PrePosition(At(0, 0), To(10, 5), Options()));
  EXPECT_FALSE(PrePosition(At(9.5, 4.5), To(10, 5), Options()));  // exactly approach_deg below
}

TEST(PrePosition, BelowTheTargetOnTheAxesThatNeedIt) {
  // Pan decreases (needs it), tilt increases by more than the approach (does not).
  auto pre = PrePosition(At(20, 0), To(10, 5), Options());
  ASSERT_TRUE(pre);
  ASSERT_TRUE(pre->pan_deg);
  EXPECT_DOUBLE_EQ(*pre->pan_deg, 9.5);
  EXPECT_FALSE(pre->tilt_deg);
  // A move shorter than the approach, increasing: still pre-positioned.
  pre = PrePosition(At(10, 4.8), To(10, 5), Options());
  ASSERT_TRUE(pre && pre->pan_deg && pre->tilt_deg);
  EXPECT_DOUBLE_EQ(*pre->pan_deg, 9.5);
  EXPECT_DOUBLE_EQ(*pre->tilt_deg, 4.5);
}

TEST(PrePosition, StaysInsideTheLimitsAndLeavesOmittedAxesAlone) {
  auto pre = PrePosition(At(0, 10), To(std::nullopt, -29.8), Options());
  ASSERT_TRUE(pre && pre->tilt_deg);
  EXPECT_FALSE(pre->pan_deg);
  EXPECT_DOUBLE_EQ(*pre->tilt_deg, -30.0);
  // A target on the lower limit has nothing below it.
  EXPECT_FALSE(PrePosition(At(0, 10), To(std::nullopt, -30.0), Options()));
  // Zoom alone is never pre-positioned.
  drivers::AbsoluteMove z;
  z.zoom = 0.5;
  EXPECT_FALSE(PrePosition(At(0, 0), z, Options()));
}

TEST(PrePosition, ZeroApproachDisablesIt) {
  ApproachOptions o = Options();
  o.approach_deg = 0;
  EXPECT_FALSE(PrePosition(At(20, 20), To(10, 5), o));
}

TEST(MoveApproachingFromBelow, PrePositionsThenMovesOnTheMockHead) {
  drivers::FakeClock clock;  // the mock's WaitIdle advances it
  drivers::MockPtz head(drivers::MockPtzOptions{}, &clock);
  ASSERT_TRUE(head.Open());
  ASSERT_TRUE(head.MoveAbsolute(To(20.0, 10.0)));
  ASSERT_TRUE(head.WaitIdle(5000));
  const int before = head.commands_accepted();
  auto r = MoveApproachingFromBelow(head, To(10.0, 5.0), Options(), 3000);
  ASSERT_TRUE(r) << r.error().ToString();
  EXPECT_EQ(head.commands_accepted(), before + 2);  // the pre-position, then the target
  ASSERT_TRUE(head.WaitIdle(5000));
  auto p = head.Position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->pan_deg, 10.0, 0.011);
  EXPECT_NEAR(p->tilt_deg, 5.0, 0.011);
  // From below already: one command.
  const int mid = head.commands_accepted();
  ASSERT_TRUE(MoveApproachingFromBelow(head, To(12.0, 7.0), Options(), 3000));
  EXPECT_EQ(head.commands_accepted(), mid + 1);
}

TEST(MoveApproachingFromBelow, RefusesATargetOutsideTheLimitsWithoutMoving) {
  drivers::FakeClock clock;
  drivers::MockPtz head(drivers::MockPtzOptions{}, &clock);
  ASSERT_TRUE(head.Open());
  const int before = head.commands_accepted();
  auto r = MoveApproachingFromBelow(head, To(175.0, 0.0), Options(), 100);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, drivers::Errc::kOutOfLimits);
  EXPECT_EQ(head.commands_accepted(), before);
}

TEST(SettleTracker, SettlesOnlyAfterTheIntervalOfStillness) {
  SettleTracker t(250, 0.01, 0.01);
  drivers::PtzPosition p = At(1.0, 2.0);
  t.Update(p, 0);
  EXPECT_FALSE(t.Settled());
  t.Update(p, 200);
  EXPECT_FALSE(t.Settled());
  // A reading that changed by more than half a step restarts the interval.
  p.pan_deg = 1.01;
  t.Update(p, 240);
  t.Update(p, 400);
  EXPECT_FALSE(t.Settled());
  t.Update(p, 490);
  EXPECT_TRUE(t.Settled());
  // Moving never counts as still.
  p.moving = true;
  t.Update(p, 1000);
  EXPECT_FALSE(t.Settled());
}

TEST(SettleTracker, ACreepWithinTheToleranceStepByStepStillRestarts) {
  SettleTracker t(100, 0.01, 0.01);
  drivers::PtzPosition p = At(0.0, 0.0);
  int64_t now = 0;
  t.Update(p, now);
  for (int i = 0; i < 20; ++i) {
    p.pan_deg += 0.004;  // below the tolerance per reading, 0.08 deg in all
    now += 20;
    t.Update(p, now);
  }
  EXPECT_FALSE(t.Settled());
}

// A frame source that hands out frames stamped as scripted (a queue of frames taken while the
// head moved, then fresh ones), or an error.
class StampedFrames final : public drivers::FrameSource {
 public:
  explicit StampedFrames(std::vector<int64_t> stamps_ns) : stamps_(std::move(stamps_ns)) {}
  std::string Name() const override { return "stamped"; }
  drivers::Result<void> Open() override { return {}; }
  void Close() override {}
  bool IsOpen() const override { return true; }
  drivers::Result<void> Start() override { return {}; }
  drivers::Result<void> Stop() override { return {}; }
  drivers::Result<drivers::Frame> Grab(int) override {
    if (next_ >= stamps_.size()) return drivers::MakeError(drivers::Errc::kDeviceGone, "unplugged");
    drivers::Frame f;
    f.sequence = next_;
    f.timestamp_ns = stamps_[next_++];
    f.grey = drivers::Image::Make(4, 4, 1);
    return f;
  }
  int Width() const override { return 4; }
  int Height() const override { return 4; }
  drivers::FrameSourceStats Stats() const override { return {}; }
  size_t grabs() const { return next_; }

 private:
  std::vector<int64_t> stamps_;
  size_t next_ = 0;
};

TEST(GrabFrameTakenAfter, TheFirstFrameAtOrAfterTheSettleMomentIsUsedAtOnce) {
  StampedFrames source({1000, 2000});
  auto f = GrabFrameTakenAfter(source, 1000, 100);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->sequence, 0u);  // stamped exactly then: fresh, and nothing thrown away
  EXPECT_EQ(source.grabs(), 1u);
}

TEST(GrabFrameTakenAfter, FramesQueuedWhileTheHeadMovedAreDropped) {
  StampedFrames source({100, 200, 300, 5000, 6000});
  auto f = GrabFrameTakenAfter(source, 4000, 100);
  ASSERT_TRUE(f.has_value());
  EXPECT_EQ(f->sequence, 3u);
  EXPECT_EQ(f->timestamp_ns, 5000);
}

TEST(GrabFrameTakenAfter, OnlyStaleFramesIsATimeoutThatSaysSo) {
  std::vector<int64_t> stale(kMaxGrabsForAFreshFrame + 2, 10);
  StampedFrames source(stale);
  auto f = GrabFrameTakenAfter(source, 4000, 100);
  ASSERT_FALSE(f.has_value());
  EXPECT_EQ(f.error().code, drivers::Errc::kTimeout);
  EXPECT_NE(f.error().message.find("before the head had settled"), std::string::npos) << f.error().message;
  EXPECT_EQ(source.grabs(), static_cast<size_t>(kMaxGrabsForAFreshFrame));  // bounded
}

TEST(GrabFrameTakenAfter, TheSourcesErrorPassesThrough) {
  StampedFrames source({10});
  auto f = GrabFrameTakenAfter(source, 4000, 100);  // one stale frame, then unplugged
  ASSERT_FALSE(f.has_value());
  EXPECT_EQ(f.error().code, drivers::Errc::kDeviceGone);
}

}  // namespace
}  // namespace ptzcal::daemon
