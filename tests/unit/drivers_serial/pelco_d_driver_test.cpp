// PelcoDDriver on a real pty against the simulated dome: absolute moves land within one encoder
// step (0.01 deg), positions match the simulator, presets obey the whitelist, the dead-man timer
// stops a latched continuous move, every injected fault ends in a successful retry or a clear
// error within its timeout, and after a hang-up the driver reconnects when the pty reappears.
#include <gtest/gtest.h>

#include <cmath>

#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/sim/sim_pelco_d.h"
#include "tests/unit/drivers_serial/test_util.h"

namespace ptzcal::drivers {
namespace {

using sim::LinkFaults;
using sim::SimPelcoDDome;
using sim::SimPelcoDOptions;
using testing::TempDir;
using testing::WaitFor;
using testing::Abs;
using testing::Cont;
using testing::Rel;

constexpr double kStepDeg = 0.01;

class PelcoDDriverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SimPelcoDOptions so;
    so.link_path = dir_.path("ttyDome");
    // A fast head keeps the suite quick; the profile shape is the same.
    so.pan.max_speed = 720.0;
    so.pan.accel = 6000.0;
    so.tilt.max_speed = 720.0;
    so.tilt.accel = 6000.0;
    Customize(so);
    sim_ = std::make_unique<SimPelcoDDome>(so);
    ASSERT_TRUE(sim_->Start());
    PelcoDOptions o;
    o.serial.path = so.link_path;
    o.serial.baud = 9600;
    o.serial.reconnect_min_ms = 5;
    o.serial.reconnect_max_ms = 50;
    o.model = *FindPelcoDModel("sim-dome");
    o.reply_timeout_ms = 60;
    o.query_retries = 2;
    o.reconnect_wait_ms = 300;
    o.idle_poll_ms = 20;
    CustomizeDriver(o);
    driver_ = std::make_unique<PelcoDDriver>(o);
    ASSERT_TRUE(driver_->Open());
  }
  void TearDown() override {
    driver_.reset();
    sim_.reset();
  }
  virtual void Customize(SimPelcoDOptions&) {}
  virtual void CustomizeDriver(PelcoDOptions&) {}

  TempDir dir_;
  std::unique_ptr<SimPelcoDDome> sim_;
  std::unique_ptr<PelcoDDriver> driver_;
};

TEST_F(PelcoDDriverTest, AbsoluteMovesLandWithinOneEncoderStep) {
  struct {
    double pan, tilt;
  } targets[] = {{37.25, -12.5}, {-135.73, 20.0}, {179.99, -89.99}, {0.0, 0.0}, {-0.01, 0.01}};
  for (const auto& t : targets) {
    ASSERT_TRUE(driver_->MoveAbsolute(Abs(t.pan, t.tilt, 0.5)));
    auto idle = driver_->WaitIdle(5000);
    ASSERT_TRUE(idle) << idle.error().ToString();
    EXPECT_NEAR(sim_->pan_deg(), t.pan, kStepDeg) << t.pan;
    EXPECT_NEAR(sim_->tilt_deg(), t.tilt, kStepDeg) << t.tilt;
    EXPECT_NEAR(sim_->zoom_raw(), 0.5 * 0x8540, 1.0);
    auto p = driver_->Position();
    ASSERT_TRUE(p) << p.error().ToString();
    EXPECT_NEAR(p->pan_deg, sim_->pan_deg(), kStepDeg);
    EXPECT_NEAR(p->tilt_deg, sim_->tilt_deg(), kStepDeg);
    EXPECT_NEAR(p->zoom, 0.5, 1.0 / 0x8540);
  }
}

TEST_F(PelcoDDriverTest, PositionMatchesTheSimulator) {
  sim_->SetPose(-42.42, 13.13, 1234);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -42.42, kStepDeg / 2);
  EXPECT_NEAR(p->tilt_deg, 13.13, kStepDeg / 2);
  EXPECT_EQ(p->zoom_raw, 1234);
}

TEST_F(PelcoDDriverTest, RelativeMoveAddsToTheReportedPosition) {
  sim_->SetPose(10.0, -5.0);
  ASSERT_TRUE(driver_->MoveRelative(Rel(2.5, -1.25)));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  EXPECT_NEAR(sim_->pan_deg(), 12.5, kStepDeg);
  EXPECT_NEAR(sim_->tilt_deg(), -6.25, kStepDeg);
}

TEST_F(PelcoDDriverTest, RejectsNonFiniteAndOutOfModelRangeWithoutSending) {
  auto before = sim_->frames_received().size();
  EXPECT_EQ(driver_->MoveAbsolute(Abs(std::nan(""))).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(driver_->MoveAbsolute(Abs(std::nullopt, 45.0)).error().code, Errc::kInvalidArgument);  // dome tilts to +30
  EXPECT_EQ(driver_->MoveContinuous(Cont(1.5)).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(sim_->frames_received().size(), before);
}

TEST_F(PelcoDDriverTest, PresetsOutsideTheWhitelistSendNothing) {
  auto before = sim_->frames_received().size();
  auto r = driver_->GoToPreset(95);  // 0x5F opens the OSD menu on many domes
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kOutOfLimits);
  EXPECT_FALSE(driver_->SetPreset(0x22));
  EXPECT_EQ(sim_->frames_received().size(), before);
  // A whitelisted preset stores and recalls the pose.
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(33.0, -3.0)));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  ASSERT_TRUE(driver_->SetPreset(3));
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(-20.0, 0.0)));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  ASSERT_TRUE(driver_->GoToPreset(3));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  EXPECT_NEAR(sim_->pan_deg(), 33.0, kStepDeg);
}

TEST_F(PelcoDDriverTest, ContinuousMoveLatchesUntilStop) {
  ASSERT_TRUE(driver_->MoveContinuous(Cont(-0.5, 0.25)));
  ASSERT_TRUE(WaitFor([&] { return sim_->pan_deg() < -3.0; }, 2000));
  ASSERT_TRUE(sim_->moving());
  EXPECT_GT(sim_->tilt_deg(), 0.0);
  EXPECT_EQ(sim_->last_speed_pan(), 32);  // round(0.5 * 63)
  ASSERT_TRUE(driver_->Stop());
  ASSERT_TRUE(WaitFor([&] { return !sim_->moving(); }, 2000));
  auto b = sim_->frames_received().back();
  EXPECT_EQ(b, pelco_d::Stop(1));
}

class PelcoDDeadmanTest : public PelcoDDriverTest {
  void CustomizeDriver(PelcoDOptions& o) override { o.deadman_ms = 80; }
};

TEST_F(PelcoDDeadmanTest, ContinuousMoveIsStoppedWhenCommandsStop) {
  ASSERT_TRUE(driver_->MoveContinuous(Cont(0.5)));
  // Keep commanding for a while: the head keeps moving.
  for (int i = 0; i < 5; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the client's command period
    ASSERT_TRUE(driver_->MoveContinuous(Cont(0.5)));
  }
  EXPECT_EQ(driver_->deadman_stops(), 0);
  // Then the client goes silent: the dead-man timer stops the head.
  ASSERT_TRUE(WaitFor([&] { return driver_->deadman_stops() == 1; }, 2000));
  ASSERT_TRUE(WaitFor([&] { return !sim_->moving(); }, 2000));
  EXPECT_EQ(sim_->frames_received().back(), pelco_d::Stop(1));
}

TEST_F(PelcoDDriverTest, LostReplyBytesAreRetried) {
  sim_->SetPose(12.34, 5.0);
  LinkFaults f;
  f.drop_sent_bytes = 3;  // the first reply loses its start
  sim_->SetLinkFaults(f);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 12.34, kStepDeg / 2);
}

TEST_F(PelcoDDriverTest, LostCommandBytesAreRetried) {
  sim_->SetPose(-7.0, 1.0);
  LinkFaults f;
  f.drop_received_bytes = 2;  // the first query never arrives whole
  sim_->SetLinkFaults(f);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -7.0, kStepDeg / 2);
}

TEST_F(PelcoDDriverTest, GarbageBetweenFramesIsSkipped) {
  sim_->SetPose(100.0, -45.0);
  LinkFaults f;
  f.garbage_replies = 3;
  f.garbage = {0xFF, 0x01, 0x00, 0x59, 0x12, 0xFF, 0x00, 0x13};  // sync bytes and a near-frame
  sim_->SetLinkFaults(f);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 100.0, kStepDeg / 2);
  EXPECT_NEAR(p->tilt_deg, -45.0, kStepDeg / 2);
}

TEST_F(PelcoDDriverTest, Rs485EchoIsNotTakenForTheReply) {
  // The echo of FF 01 00 51 00 00 52 is a valid frame from address 1: matching by opcode
  // (0x59) is what keeps it from being read as a pan of 0.
  sim_->SetPose(55.5, 0.0);
  LinkFaults f;
  f.rs485_echo = true;
  sim_->SetLinkFaults(f);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 55.5, kStepDeg / 2);
}

class PelcoDEchoDiscardTest : public PelcoDDriverTest {
  void CustomizeDriver(PelcoDOptions& o) override { o.serial.rs485 = Rs485Mode::kDiscardEcho; }
};

TEST_F(PelcoDEchoDiscardTest, EchoIsReadBackAndDiscarded) {
  LinkFaults f;
  f.rs485_echo = true;
  sim_->SetLinkFaults(f);
  sim_->SetPose(-66.6, 6.0);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, -66.6, kStepDeg / 2);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(1.0)));
  f.rs485_echo = false;  // now the echo is missing: a clear error, not a hang
  sim_->SetLinkFaults(f);
  auto t0 = std::chrono::steady_clock::now();
  auto r = driver_->MoveAbsolute(Abs(2.0));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
}

TEST_F(PelcoDDriverTest, MissingRepliesTimeOutWithinTheBound) {
  LinkFaults f;
  f.mute_replies = 1000;
  sim_->SetLinkFaults(f);
  auto t0 = std::chrono::steady_clock::now();
  auto p = driver_->Position();
  auto took = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kTimeout);
  // 3 attempts x 60 ms, plus scheduling slack.
  EXPECT_LT(took, std::chrono::milliseconds(1500));
  EXPECT_GE(took, std::chrono::milliseconds(170));
}

TEST_F(PelcoDDriverTest, LateRepliesWithinTheTimeoutSucceedLaterOnesFail) {
  sim_->SetPose(3.0, 0.0);
  LinkFaults f;
  f.reply_delay_ms = 20;
  sim_->SetLinkFaults(f);
  EXPECT_TRUE(driver_->Position());
  f.reply_delay_ms = 400;  // later than all three 60 ms attempts: a timeout, stale replies flushed
  sim_->SetLinkFaults(f);
  auto p = driver_->Position();
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kTimeout);
}

TEST_F(PelcoDDriverTest, ReconnectsAfterHangUpWhenThePtyReappears) {
  ASSERT_TRUE(driver_->Position());
  sim_->HangUp();
  auto gone = driver_->Position();
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kDeviceGone);
  auto still = driver_->Position();  // not back yet: bounded by reconnect_wait_ms
  ASSERT_FALSE(still);
  EXPECT_EQ(still.error().code, Errc::kDeviceGone);
  ASSERT_TRUE(sim_->Reappear());
  sim_->SetPose(21.0, -2.0);
  auto p = driver_->Position();
  ASSERT_TRUE(p) << p.error().ToString();
  EXPECT_NEAR(p->pan_deg, 21.0, kStepDeg / 2);
  EXPECT_EQ(driver_->reconnect_count(), 1);
  ASSERT_TRUE(driver_->MoveAbsolute(Abs(25.0)));
  ASSERT_TRUE(driver_->WaitIdle(3000));
  EXPECT_NEAR(sim_->pan_deg(), 25.0, kStepDeg);
}

TEST(PelcoDModelTest, TiltConventionsOfTheProtocolsDoc) {
  auto bit = *FindPelcoDModel("bit-cctv");
  // BIT-CCTV: an upward angle a is sent as 36000 - 100 a, a downward one as 100 |a| (§2.6).
  EXPECT_EQ(PelcoDDriver::TiltWord(bit, 5.0), 36000 - 500);
  EXPECT_EQ(PelcoDDriver::TiltWord(bit, -45.0), 4500);
  EXPECT_NEAR(PelcoDDriver::TiltDeg(bit, 36000 - 500), 5.0, 1e-12);
  auto gen = *FindPelcoDModel("generic");
  EXPECT_EQ(PelcoDDriver::PanWord(gen, 90.0), 9000);
  EXPECT_EQ(PelcoDDriver::PanWord(gen, -1.0), 35900);
  EXPECT_EQ(PelcoDDriver::PanWord(gen, 361.0), 100);
  EXPECT_NEAR(PelcoDDriver::PanDeg(gen, 35900), -1.0, 1e-12);
  EXPECT_FALSE(FindPelcoDModel("nope"));
}

TEST(PelcoDOneWayTest, DeadReckonsWithoutReplies) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  PelcoDOptions o;
  o.serial.path = pty->slave_path();
  o.expect_replies = false;
  PelcoDDriver d(o);
  ASSERT_TRUE(d.Open());
  EXPECT_FALSE(d.Capabilities().reports_position);
  ASSERT_TRUE(d.MoveAbsolute(Abs(12.0, -3.0)));
  auto p = d.Position();
  ASSERT_TRUE(p);
  EXPECT_EQ(p->pan_deg, 12.0);
  EXPECT_EQ(p->tilt_deg, -3.0);
  auto sent = testing::DrainMaster(pty->master(), 50);
  std::vector<uint8_t> expect;
  for (auto f : {pelco_d::SetPanCentideg(1, 1200), pelco_d::SetTiltRaw(1, 35700)}) {
    auto b = f.Bytes();
    expect.insert(expect.end(), b.begin(), b.end());
  }
  EXPECT_EQ(sent, expect);
  EXPECT_EQ(d.WaitIdle(100).error().code, Errc::kNotSupported);
}

}  // namespace
}  // namespace ptzcal::drivers
