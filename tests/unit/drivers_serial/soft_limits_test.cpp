// SoftLimitedPtz: a move outside the soft limits sends no byte (the test reads the pty master and
// sees nothing), a move inside sends its frames, relative moves are checked as the absolute
// target they mean, a continuous move is stopped at the limit from the reported position (or
// after max_continuous_ms on a head that reports nothing), and invalid limits are refused.
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/common/soft_limits.h"
#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/serial/pty.h"
#include "drivers/sim/sim_pelco_d.h"
#include "tests/unit/drivers_serial/test_util.h"

namespace ptzcal::drivers {
namespace {

using testing::Abs;
using testing::Cont;
using testing::DrainMaster;
using testing::Rel;
using testing::TempDir;
using testing::WaitFor;

SoftLimits PanTilt(double pan_lo, double pan_hi, double tilt_lo, double tilt_hi) {
  SoftLimits l;
  l.pan_deg = AxisRange{pan_lo, pan_hi};
  l.tilt_deg = AxisRange{tilt_lo, tilt_hi};
  return l;
}

TEST(SoftLimitsTest, MoveOutsideTheLimitsSendsNoByte) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  PelcoDOptions o;
  o.serial.path = pty->slave_path();
  o.expect_replies = false;  // nothing answers on this bare pty
  SoftLimits l = PanTilt(-90, 90, -30, 10);
  l.zoom = AxisRange{0.0, 0.5};
  SoftLimitedPtz ptz(std::make_unique<PelcoDDriver>(o), l);
  ASSERT_TRUE(ptz.Open());
  DrainMaster(pty->master(), 10);
  for (const auto& m : {Abs(90.01), Abs(0.0, 10.5), Abs(-120.0, 0.0), Abs(0.0, 0.0, 0.6),
                        Abs(0.0, 0.0, std::nullopt, 0.9 * 0xFFFF)}) {
    auto r = ptz.MoveAbsolute(m);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kOutOfLimits);
  }
  auto home = SoftLimitedPtz(std::make_unique<PelcoDDriver>(o), PanTilt(10, 20, -5, 5)).Home();
  EXPECT_EQ(home.error().code, Errc::kOutOfLimits);  // home (0, 0) is outside [10, 20]
  EXPECT_TRUE(DrainMaster(pty->master(), 100).empty()) << "a refused move wrote to the device";
  // The positive control: a move inside the limits does write its frames.
  ASSERT_TRUE(ptz.MoveAbsolute(Abs(45.0, -10.0)));
  auto sent = DrainMaster(pty->master(), 100);
  std::vector<uint8_t> expect;
  for (auto f : {pelco_d::SetPanCentideg(1, 4500), pelco_d::SetTiltRaw(1, 35000)}) {
    auto b = f.Bytes();
    expect.insert(expect.end(), b.begin(), b.end());
  }
  EXPECT_EQ(sent, expect);
}

TEST(SoftLimitsTest, ContinuousMoveWithoutPositionNeedsAMaximumDuration) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  PelcoDOptions o;
  o.serial.path = pty->slave_path();
  o.expect_replies = false;
  SoftLimitedPtz refused(std::make_unique<PelcoDDriver>(o), PanTilt(-90, 90, -30, 10));
  ASSERT_TRUE(refused.Open());
  DrainMaster(pty->master(), 10);
  EXPECT_EQ(refused.MoveContinuous(Cont(0.5)).error().code, Errc::kOutOfLimits);
  EXPECT_TRUE(DrainMaster(pty->master(), 50).empty());
  refused.Close();
  SoftLimits l = PanTilt(-90, 90, -30, 10);
  l.max_continuous_ms = 60;
  SoftLimitedPtz timed(std::make_unique<PelcoDDriver>(o), l);
  ASSERT_TRUE(timed.Open());
  ASSERT_TRUE(timed.MoveContinuous(Cont(0.5)));
  EXPECT_TRUE(timed.continuous_active());
  auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(WaitFor([&] { return timed.Service().value_or(false); }, 1000));
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(50));
  auto sent = DrainMaster(pty->master(), 50);
  auto stop = pelco_d::Stop(1).Bytes();
  ASSERT_GE(sent.size(), 14u);
  EXPECT_TRUE(std::equal(stop.begin(), stop.end(), sent.end() - 7)) << "the last frame is the stop";
}

class SoftLimitsSimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    sim::SimPelcoDOptions so;
    so.link_path = dir_.path("tty");
    so.pan.max_speed = 100.0;
    so.pan.accel = 1000.0;
    sim_ = std::make_unique<sim::SimPelcoDDome>(so);
    ASSERT_TRUE(sim_->Start());
    PelcoDOptions o;
    o.serial.path = so.link_path;
    o.serial.baud = 9600;
    o.model = *FindPelcoDModel("sim-dome");
    o.model.max_pan_dps = 100.0;  // what the driver advertises for the lookahead
    o.reply_timeout_ms = 60;
    SoftLimits l = PanTilt(-10, 10, -20, 20);
    l.lookahead_ms = 60;
    l.service_period_ms = 10;
    ptz_ = std::make_unique<SoftLimitedPtz>(std::make_unique<PelcoDDriver>(o), l);
    ASSERT_TRUE(ptz_->Open());
  }
  TempDir dir_;
  std::unique_ptr<sim::SimPelcoDDome> sim_;
  std::unique_ptr<SoftLimitedPtz> ptz_;
};

TEST_F(SoftLimitsSimTest, ContinuousMoveIsStoppedAtTheLimit) {
  ASSERT_TRUE(ptz_->MoveContinuous(Cont(0.5)));  // 50 deg/s towards +10
  auto r = ptz_->WaitIdle(3000);
  ASSERT_TRUE(r) << r.error().ToString();
  EXPECT_FALSE(ptz_->continuous_active());
  EXPECT_LE(sim_->pan_deg(), 10.0);
  EXPECT_GT(sim_->pan_deg(), 5.0) << "stopped far too early";
  // Already at the limit: a further move outward is refused, inward accepted.
  sim_->SetPose(10.0, 0.0);
  auto before = sim_->frames_received().size();
  EXPECT_EQ(ptz_->MoveContinuous(Cont(0.2)).error().code, Errc::kOutOfLimits);
  auto after = sim_->frames_received();
  for (size_t i = before; i < after.size(); ++i) EXPECT_EQ(after[i].cmd2 & 1, 1) << "only queries were sent";
  EXPECT_TRUE(ptz_->MoveContinuous(Cont(-0.2)));
  ASSERT_TRUE(ptz_->Stop());
}

TEST_F(SoftLimitsSimTest, RelativeMoveIsCheckedAsItsAbsoluteTarget) {
  sim_->SetPose(8.0, 0.0);
  auto before = sim_->frames_received().size();
  auto r = ptz_->MoveRelative(Rel(3.0));  // 8 + 3 = 11 > 10
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kOutOfLimits);
  auto frames = sim_->frames_received();
  for (size_t i = before; i < frames.size(); ++i)
    EXPECT_TRUE(frames[i].cmd2 == static_cast<uint8_t>(pelco_d::Op::kQueryPan) ||
                frames[i].cmd2 == static_cast<uint8_t>(pelco_d::Op::kQueryTilt) ||
                frames[i].cmd2 == static_cast<uint8_t>(pelco_d::Op::kQueryZoom))
        << "a refused relative move sent more than the position query";
  ASSERT_TRUE(ptz_->MoveRelative(Rel(1.5)));
  ASSERT_TRUE(ptz_->WaitIdle(2000));
  EXPECT_NEAR(sim_->pan_deg(), 9.5, 0.01);
}

TEST(SoftLimitsValidationTest, InvalidLimitsAreRefusedAtOpen) {
  SoftLimits l;
  l.pan_deg = AxisRange{10, -10};
  EXPECT_FALSE(ValidateSoftLimits(l));
  l.pan_deg = AxisRange{-10, std::nan("")};
  EXPECT_FALSE(ValidateSoftLimits(l));
  l = {};
  l.zoom = AxisRange{0.0, 2.0};
  EXPECT_FALSE(ValidateSoftLimits(l));
  EXPECT_TRUE(ValidateSoftLimits(SoftLimits{}));
  auto pty = Pty::Create();
  PelcoDOptions o;
  o.serial.path = pty->slave_path();
  SoftLimits bad;
  bad.tilt_deg = AxisRange{5, -5};
  SoftLimitedPtz p(std::make_unique<PelcoDDriver>(o), bad);
  EXPECT_EQ(p.Open().error().code, Errc::kInvalidArgument);
  EXPECT_FALSE(p.IsOpen());
}

}  // namespace
}  // namespace ptzcal::drivers
