// Cia402PanTilt against Cia402DriveSim: on FakeCanIo's socketpair always, and on vcan0 (the
// simulator on a second raw socket) when that interface exists, else skipped with a message.
// Expected positions come from the axis configuration (counts = zero + deg * counts/deg * dir).
#include "drivers/can/cia402.h"

#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <ostream>

#include "tests/support/can/cia402_drive_sim.h"
#include "tests/support/can/fake_can_io.h"

namespace ptzcal::drivers {
namespace {

using testing::Cia402DriveSim;
using testing::FakeCanIo;
using testing::SimNodeOptions;
using testing::SimSdoEvent;

constexpr uint8_t kPan = 5;
constexpr uint8_t kTilt = 6;

enum class Transport { kSocketpair, kVcan };
void PrintTo(Transport t, std::ostream* os) { *os << (t == Transport::kSocketpair ? "socketpair" : "vcan"); }

class DriversCanCia402Test : public ::testing::TestWithParam<Transport> {
 protected:
  void SetUp() override {
    if (GetParam() == Transport::kVcan) {
      const char* name = std::getenv("PTZCAL_TEST_VCAN");
      interface_ = name != nullptr && *name != '\0' ? name : "vcan0";
      const int fd = testing::OpenRawCanSocket(interface_);
      if (fd < 0)
        GTEST_SKIP() << "no CAN interface " << interface_ << " (" << std::strerror(-fd)
                     << "); to run on vcan: sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && "
                        "sudo ip link set up vcan0 (docs/hardware.md)";
      vcan_fd_ = fd;
      bus_fd_ = fd;
      io_ = &SystemCanIo();
    } else {
      fake_ = std::make_unique<FakeCanIo>();
      interface_ = fake_->InterfaceName();
      bus_fd_ = fake_->BusFd();
      io_ = fake_.get();
    }
  }
  void TearDown() override {
    driver_.reset();
    if (sim_) sim_->Stop();
    sim_.reset();
    if (vcan_fd_ >= 0) ::close(vcan_fd_);
  }

  void StartSim(SimNodeOptions pan = {}, SimNodeOptions tilt = {}) {
    pan.node = kPan;
    tilt.node = kTilt;
    if (tilt.initial_position == 0) tilt.initial_position = 50000;  // tilt's zero
    sim_ = std::make_unique<Cia402DriveSim>(bus_fd_, std::vector<SimNodeOptions>{pan, tilt});
    sim_->Start();
  }

  Cia402Options Options() const {
    Cia402Options o;
    o.can_interface = interface_;
    o.pan = {kPan, 1000.0, 1, 0, -170.0, 170.0, 200000, 2000000};
    o.tilt = {kTilt, 2000.0, -1, 50000, -30.0, 90.0, 200000, 2000000};
    // Short, but with room for a loaded 2-core CI machine: the simulator is another thread.
    o.sdo_timeout_ms = 250;
    o.heartbeat_period_ms = 100;
    o.heartbeat_lost_periods = 3;
    o.enable_timeout_ms = 1000;
    o.setpoint_timeout_ms = 500;
    o.poll_interval_ms = 2;
    return o;
  }

  Cia402PanTilt& Open(const Cia402Options& o) {
    driver_ = std::make_unique<Cia402PanTilt>(o, io_);
    auto r = driver_->Open();
    EXPECT_TRUE(r) << r.error().ToString();
    return *driver_;
  }
  Cia402PanTilt& Open() { return Open(Options()); }

  static int32_t Counts(const Cia402AxisConfig& c, double deg) {
    return static_cast<int32_t>(std::lround(c.zero_counts + deg * c.counts_per_deg * c.direction));
  }

  std::unique_ptr<FakeCanIo> fake_;
  int vcan_fd_ = -1;
  int bus_fd_ = -1;
  CanIo* io_ = nullptr;
  std::string interface_;
  std::unique_ptr<Cia402DriveSim> sim_;
  std::unique_ptr<Cia402PanTilt> driver_;
};

TEST(DriversCanCia402StateTest, DecodesTheStatuswordTable) {
  EXPECT_EQ(DecodeCia402State(0x0000), Cia402State::kNotReadyToSwitchOn);
  EXPECT_EQ(DecodeCia402State(0x0250), Cia402State::kSwitchOnDisabled);
  EXPECT_EQ(DecodeCia402State(0x0231), Cia402State::kReadyToSwitchOn);
  EXPECT_EQ(DecodeCia402State(0x0233), Cia402State::kSwitchedOn);
  EXPECT_EQ(DecodeCia402State(0x1637), Cia402State::kOperationEnabled);  // the doc's example, bits 10 and 12 set
  EXPECT_EQ(DecodeCia402State(0x0017), Cia402State::kQuickStopActive);
  EXPECT_EQ(DecodeCia402State(0x001F), Cia402State::kFaultReactionActive);
  EXPECT_EQ(DecodeCia402State(0x0218), Cia402State::kFault);
}

TEST_P(DriversCanCia402Test, OpenConfiguresAndEnablesBothAxes) {
  StartSim();
  Cia402PanTilt& d = Open();
  ASSERT_TRUE(d.IsOpen());
  for (uint8_t node : {kPan, kTilt}) {
    EXPECT_EQ(DecodeCia402State(sim_->StatuswordOf(node)), Cia402State::kOperationEnabled) << int(node);
    EXPECT_EQ(sim_->HeartbeatMs(node), 100);
    // NMT commands are unconfirmed: give the simulator its moment to take NMT start.
    EXPECT_TRUE(Cia402DriveSim::WaitFor([&] { return sim_->NmtStateOf(node) == 0x05; }, 1000));
    // The enable sequence, in order: shutdown, switch on, enable operation.
    const auto cws = sim_->Controlwords(node);
    ASSERT_GE(cws.size(), 3u);
    EXPECT_EQ(cws[0], 0x0006);
    EXPECT_EQ(cws[1], 0x0007);
    EXPECT_EQ(cws[2], 0x000F);
  }
  EXPECT_EQ(d.Name(), "cia402[" + interface_ + "#5,6]");
  const auto caps = d.Capabilities();
  EXPECT_FALSE(caps.has_zoom);
  EXPECT_DOUBLE_EQ(caps.max_pan_speed_dps, 200.0);
  EXPECT_DOUBLE_EQ(caps.tilt_step_deg, 0.0005);
}

TEST_P(DriversCanCia402Test, EnableFromFault) {
  SimNodeOptions pan;
  pan.start_in_fault = true;
  pan.initial_fault_code = 0x2310;
  StartSim(pan);
  Cia402PanTilt& d = Open();
  ASSERT_TRUE(d.IsOpen());
  EXPECT_EQ(DecodeCia402State(sim_->StatuswordOf(kPan)), Cia402State::kOperationEnabled);
  // Fault reset is a rising edge of bit 7: low first, then 0x0080, then the enable sequence.
  const auto cws = sim_->Controlwords(kPan);
  ASSERT_GE(cws.size(), 5u);
  EXPECT_EQ(cws[0], 0x0000);
  EXPECT_EQ(cws[1], 0x0080);
  EXPECT_EQ(cws[2], 0x0006);
  EXPECT_EQ(cws[3], 0x0007);
  EXPECT_EQ(cws[4], 0x000F);
}

TEST_P(DriversCanCia402Test, AbsoluteMovesOnBothAxesReachTheirTargets) {
  StartSim();
  Cia402PanTilt& d = Open();
  const Cia402Options o = Options();
  AbsoluteMove m;
  m.pan_deg = 30.0;
  m.tilt_deg = -10.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  auto idle = d.WaitIdle(5000);
  ASSERT_TRUE(idle) << idle.error().ToString();
  EXPECT_EQ(sim_->PositionCounts(kPan), Counts(o.pan, 30.0));    // 30000
  EXPECT_EQ(sim_->PositionCounts(kTilt), Counts(o.tilt, -10.0));  // 50000 + 20000
  EXPECT_EQ(sim_->PositionCounts(kTilt), 70000);
  auto p = d.Position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->pan_deg, 30.0, 1e-12);
  EXPECT_NEAR(p->tilt_deg, -10.0, 1e-12);
  EXPECT_FALSE(p->moving);

  // A second move on the same axes: the edge discipline lets every set-point through.
  m.pan_deg = -45.5;
  m.tilt_deg = 20.25;
  m.speed = 0.5;
  ASSERT_TRUE(d.MoveAbsolute(m));
  EXPECT_EQ(sim_->ProfileVelocity(kPan), 100000u);
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), Counts(o.pan, -45.5));
  EXPECT_EQ(sim_->PositionCounts(kTilt), Counts(o.tilt, 20.25));
  EXPECT_EQ(sim_->AcceptedSetPoints(kPan), 2);
  EXPECT_EQ(sim_->AcceptedSetPoints(kTilt), 2);

  // Relative and home.
  RelativeMove r;
  r.pan_deg = 5.0;
  ASSERT_TRUE(d.MoveRelative(r));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), Counts(o.pan, -40.5));
  ASSERT_TRUE(d.Home());
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), 0);
  EXPECT_EQ(sim_->PositionCounts(kTilt), 50000);
}

TEST_P(DriversCanCia402Test, SetPointHandshakeOrder) {
  StartSim();
  Cia402PanTilt& d = Open();
  AbsoluteMove m;
  m.pan_deg = 12.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(d.WaitIdle(5000));
  const auto ev = sim_->Events(kPan);
  // The write of the target, confirmed (no abort) ...
  size_t i = 0;
  while (i < ev.size() && !(ev[i].kind == SimSdoEvent::Kind::kWrite && ev[i].index == 0x607A)) ++i;
  ASSERT_LT(i, ev.size());
  EXPECT_EQ(static_cast<int32_t>(ev[i].value), 12000);
  EXPECT_EQ(ev[i].abort_code, 0u);
  // ... then the controlword with bit 4, with no controlword write in between ...
  size_t j = i + 1;
  while (j < ev.size() && !(ev[j].kind == SimSdoEvent::Kind::kWrite && ev[j].index == 0x6040)) ++j;
  ASSERT_LT(j, ev.size());
  EXPECT_EQ(ev[j].value & 0x10, 0x10u) << std::hex << ev[j].value;
  // ... then statusword reads until one shows set-point acknowledge (bit 12) ...
  size_t k = j + 1;
  bool acked = false;
  for (; k < ev.size(); ++k) {
    if (ev[k].kind == SimSdoEvent::Kind::kWrite && ev[k].index == 0x6040) break;
    if (ev[k].kind == SimSdoEvent::Kind::kRead && ev[k].index == 0x6041 && (ev[k].value & 0x1000) != 0) acked = true;
  }
  EXPECT_TRUE(acked) << "bit 4 was cleared before the acknowledge was seen";
  // ... and only then bit 4 cleared.
  ASSERT_LT(k, ev.size());
  EXPECT_EQ(ev[k].value & 0x10, 0u);
  EXPECT_EQ(ev[k].value & 0x0F, 0x0Fu);  // still enabled
}

TEST_P(DriversCanCia402Test, LateSetPointAcknowledgeIsAwaited) {
  // A drive that raises bit 12 30 ms late drops the set-point if bit 4 falls earlier.
  SimNodeOptions slow;
  slow.ack_delay_ms = 30;
  StartSim(slow, slow);
  Cia402PanTilt& d = Open();
  AbsoluteMove m;
  m.pan_deg = 8.0;
  m.tilt_deg = 4.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), Counts(Options().pan, 8.0));
  EXPECT_EQ(sim_->PositionCounts(kTilt), Counts(Options().tilt, 4.0));
}

TEST_P(DriversCanCia402Test, AcknowledgeAlreadyHighAfterEnable) {
  // Some integrated motors show bit 12 high after enable (canopen #678): bit 4 must first be
  // low and bit 12 seen low, or the rising edge is ignored.
  SimNodeOptions quirky;
  quirky.ack_high_after_enable = true;
  StartSim(quirky, quirky);
  Cia402PanTilt& d = Open();
  AbsoluteMove m;
  m.pan_deg = -7.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), -7000);
  EXPECT_EQ(sim_->AcceptedSetPoints(kPan), 1);
}

TEST_P(DriversCanCia402Test, LostHeartbeatIsReportedWithItsCode) {
  StartSim();
  Cia402PanTilt& d = Open();
  ASSERT_TRUE(d.Position());
  sim_->SetHeartbeatEnabled(kTilt, false);
  // Nothing is sent while waiting for the verdict except the driver's own polls.
  ASSERT_TRUE(Cia402DriveSim::WaitFor([&] { return !d.Master().CheckHeartbeat(kTilt) || !d.Position(); }, 3000));
  auto p = d.Position();
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kDeviceGone);
  EXPECT_NE(p.error().message.find("node 6"), std::string::npos) << p.error().message;
  EXPECT_NE(p.error().message.find("0x8130"), std::string::npos) << p.error().message;
  AbsoluteMove m;
  m.tilt_deg = 1.0;
  auto mv = d.MoveAbsolute(m);
  ASSERT_FALSE(mv);
  EXPECT_EQ(mv.error().code, Errc::kDeviceGone);
  // The pan drive, still beating, is not blamed.
  EXPECT_TRUE(d.Master().CheckHeartbeat(kPan));
}

TEST_P(DriversCanCia402Test, SdoAbortIsReportedWithItsCode) {
  StartSim();
  sim_->RejectAccess(kPan, 0x6081, 0, 0x06090031);  // value too high
  driver_ = std::make_unique<Cia402PanTilt>(Options(), io_);
  auto r = driver_->Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceError);
  EXPECT_NE(r.error().message.find("0x06090031"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("profile velocity"), std::string::npos) << r.error().message;
  EXPECT_EQ(driver_->Master().LastAbortCode(kPan), 0x06090031u);
  EXPECT_FALSE(driver_->IsOpen());
}

TEST_P(DriversCanCia402Test, SilentDriveTimesOutAndIsSentAnAbort) {
  StartSim();
  Cia402PanTilt& d = Open();
  sim_->SetSilent(kPan, true);
  const auto t0 = std::chrono::steady_clock::now();
  auto p = d.Position();
  // A hang detector, not a speed target: the call must end, long before the test timeout.
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5));
  ASSERT_FALSE(p);
  EXPECT_TRUE(p.error().code == Errc::kTimeout || p.error().code == Errc::kDeviceGone) << p.error().ToString();
  ASSERT_TRUE(Cia402DriveSim::WaitFor(
      [&] {
        for (const auto& e : sim_->Events(kPan))
          if (e.kind == SimSdoEvent::Kind::kAbortFromClient && e.abort_code == 0x05040000) return true;
        return false;
      },
      2000));
}

TEST_P(DriversCanCia402Test, StopIssuesAQuickStop) {
  StartSim();
  Cia402Options o = Options();
  o.pan.max_velocity_cps = 20000;  // 20 deg/s: a 160 deg move lasts seconds
  Cia402PanTilt& d = Open(o);
  AbsoluteMove m;
  m.pan_deg = 160.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(Cia402DriveSim::WaitFor([&] { return sim_->PositionCounts(kPan) > 2000; }, 3000));
  ASSERT_TRUE(d.Stop());
  for (uint8_t node : {kPan, kTilt}) {
    const auto cws = sim_->Controlwords(node);
    ASSERT_FALSE(cws.empty());
    EXPECT_EQ(cws.back() & 0x06, 0x02) << "not a quick stop: " << std::hex << cws.back();  // bit 1 set, bit 2 clear
  }
  ASSERT_TRUE(d.WaitIdle(3000));
  const int32_t stopped_at = sim_->PositionCounts(kPan);
  EXPECT_LT(stopped_at, 160000);
  EXPECT_FALSE(sim_->Moving(kPan));
  auto p = d.Position();
  ASSERT_TRUE(p);
  EXPECT_NEAR(p->pan_deg, stopped_at / 1000.0, 1e-12);
  // The next move re-enables the drive and completes.
  m.pan_deg = 1.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kPan), 1000);
}

TEST_P(DriversCanCia402Test, FaultDuringMoveIsReportedWithEmcyAndRecovered) {
  StartSim();
  Cia402Options o = Options();
  o.tilt.max_velocity_cps = 20000;
  Cia402PanTilt& d = Open(o);
  AbsoluteMove m;
  m.tilt_deg = 60.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  sim_->InjectFault(kTilt, 0x4310);  // excess temperature
  auto idle = d.WaitIdle(3000);
  ASSERT_FALSE(idle);
  EXPECT_EQ(idle.error().code, Errc::kDeviceError);
  EXPECT_NE(idle.error().message.find("node 6"), std::string::npos) << idle.error().message;
  EXPECT_NE(idle.error().message.find("0x4310"), std::string::npos) << idle.error().message;
  ASSERT_TRUE(d.Master().LastEmcy(kTilt));
  EXPECT_EQ(d.Master().LastEmcy(kTilt)->code, 0x4310);
  // The next move resets the fault and runs.
  m.tilt_deg = 2.0;
  ASSERT_TRUE(d.MoveAbsolute(m));
  ASSERT_TRUE(d.WaitIdle(5000));
  EXPECT_EQ(sim_->PositionCounts(kTilt), Counts(o.tilt, 2.0));
}

TEST_P(DriversCanCia402Test, BadRequestsSendNothing) {
  StartSim();
  Cia402PanTilt& d = Open();
  const size_t before = sim_->Events(kPan).size();
  AbsoluteMove m;
  m.pan_deg = std::nan("");
  EXPECT_EQ(d.MoveAbsolute(m).error().code, Errc::kInvalidArgument);
  m.pan_deg = 10.0;
  m.speed = 0.0;
  EXPECT_EQ(d.MoveAbsolute(m).error().code, Errc::kInvalidArgument);
  m.speed = 1.0;
  m.zoom = 0.5;
  EXPECT_EQ(d.MoveAbsolute(m).error().code, Errc::kNotSupported);
  m.zoom.reset();
  m.pan_deg = 1e9;  // beyond 32-bit counts
  EXPECT_EQ(d.MoveAbsolute(m).error().code, Errc::kInvalidArgument);
  EXPECT_EQ(d.MoveContinuous(ContinuousMove{0.5, 0, 0}).error().code, Errc::kNotSupported);
  EXPECT_EQ(sim_->Events(kPan).size(), before);
}

TEST_P(DriversCanCia402Test, ConfigurationIsValidatedBeforeTheBusIsTouched) {
  StartSim();
  auto expect_invalid = [&](Cia402Options o) {
    Cia402PanTilt d(o, io_);
    auto r = d.Open();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kInvalidArgument) << r.error().message;
  };
  Cia402Options o = Options();
  o.tilt.node_id = kPan;
  expect_invalid(o);
  o = Options();
  o.pan.node_id = 0;
  expect_invalid(o);
  o = Options();
  o.pan.counts_per_deg = 0.0;
  expect_invalid(o);
  o = Options();
  o.tilt.direction = 2;
  expect_invalid(o);
  o = Options();
  o.sdo_timeout_ms = 0;
  expect_invalid(o);
  EXPECT_EQ(sim_->FramesReceived(), 0);

  Cia402PanTilt closed(Options(), io_);
  EXPECT_EQ(closed.Position().error().code, Errc::kNotOpen);
  EXPECT_EQ(closed.WaitIdle(10).error().code, Errc::kNotOpen);
}

TEST_P(DriversCanCia402Test, BusOffIsDeviceGone) {
  if (GetParam() == Transport::kVcan) GTEST_SKIP() << "error frames cannot be injected on vcan";
  StartSim();
  Cia402PanTilt& d = Open();
  sim_->SendRaw(MakeFrame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  auto p = d.Position();
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kDeviceGone);
  EXPECT_NE(p.error().message.find("bus-off"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(DriversCan, DriversCanCia402Test, ::testing::Values(Transport::kSocketpair, Transport::kVcan),
                         [](const ::testing::TestParamInfo<Transport>& info) {
                           return info.param == Transport::kSocketpair ? std::string("Socketpair") : std::string("Vcan");
                         });

}  // namespace
}  // namespace ptzcal::drivers
