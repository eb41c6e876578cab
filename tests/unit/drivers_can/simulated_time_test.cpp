// The CAN port, CANopen and CiA 402 timeouts run on the injected clock: with nothing on the bus
// (FakeCanIo's far end left silent) a long timeout ends at exactly its deadline on simulated time
// and costs no wall time; a heartbeat lost for minutes is seen without waiting minutes.
#include <gtest/gtest.h>

#include <chrono>

#include "drivers/can/canopen.h"
#include "drivers/can/cia402.h"
#include "drivers/common/clock.h"
#include "tests/support/can/fake_can_io.h"

namespace ptzcal::drivers {
namespace {

using testing::FakeCanIo;

constexpr int64_t kMs = 1000000;

template <typename F>
int64_t WallMs(F&& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
}

class CanSimulatedTime : public ::testing::Test {
 protected:
  void SetUp() override {
    CanPortOptions o;
    o.interface = io_.InterfaceName();
    port_ = std::make_unique<CanPort>(o, &io_, &clock_);
    ASSERT_TRUE(port_->Open());
  }
  FakeCanIo io_;
  FakeClock clock_{7 * kMs};
  std::unique_ptr<CanPort> port_;
};

TEST_F(CanSimulatedTime, ReceiveTimesOutAtTheDeadline) {
  Result<can_frame> f;
  const int64_t wall = WallMs([&] { f = port_->Receive(120000); });
  ASSERT_FALSE(f);
  EXPECT_EQ(f.error().code, Errc::kTimeout);
  EXPECT_EQ(clock_.NowNs(), 7 * kMs + 120000 * kMs);
  EXPECT_LT(wall, 2000);
}

TEST_F(CanSimulatedTime, FullTransmitQueueBacksOffOnTheInjectedClock) {
  io_.FailWrites(1 << 20, ENOBUFS);  // the queue never drains
  Result<void> r;
  const int64_t wall = WallMs([&] { r = port_->Send(MakeFrame(0x605, {0x40, 0x41, 0x60, 0x00}), 30000); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kBusy);
  EXPECT_GE(clock_.NowNs(), 7 * kMs + 30000 * kMs);
  EXPECT_LT(wall, 2000);
}

TEST_F(CanSimulatedTime, SdoTimeoutOfASilentNode) {
  CanOpenMaster master(port_.get());
  Result<uint32_t> v;
  const int64_t wall = WallMs([&] { v = master.SdoUpload(5, 0x6041, 0, 60000); });
  ASSERT_FALSE(v);
  EXPECT_EQ(v.error().code, Errc::kTimeout) << v.error().ToString();
  EXPECT_EQ(clock_.NowNs(), 7 * kMs + 60000 * kMs);
  EXPECT_LT(wall, 2000);
}

TEST_F(CanSimulatedTime, HeartbeatLostAfterMinutesOfSimulatedSilence) {
  CanOpenMaster master(port_.get());
  master.WatchHeartbeat(5, 300000);  // a 5-minute limit
  ASSERT_TRUE(master.Pump(299000));
  EXPECT_TRUE(master.CheckHeartbeat(5)) << "silent for 299 s of a 300 s limit";
  ASSERT_TRUE(master.Pump(2000));
  auto r = master.CheckHeartbeat(5);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
}

TEST(CanSimulatedTimeCia402, OpenOfAbsentDrivesTimesOutOnTheInjectedClock) {
  FakeCanIo io;
  FakeClock clock;
  Cia402Options o;
  o.can_interface = io.InterfaceName();
  o.pan.node_id = 5;
  o.pan.counts_per_deg = 100;
  o.pan.max_velocity_cps = 1000;
  o.pan.acceleration_cps2 = 5000;
  o.tilt = o.pan;
  o.tilt.node_id = 6;
  o.sdo_timeout_ms = 25000;
  Cia402PanTilt drive(o, &io, &clock);
  Result<void> r;
  const int64_t wall = WallMs([&] { r = drive.Open(); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout) << r.error().ToString();
  EXPECT_GE(clock.NowNs(), 25000 * kMs) << "at least one SDO timeout passed on the injected clock";
  EXPECT_LT(wall, 2000);
}

}  // namespace
}  // namespace ptzcal::drivers
