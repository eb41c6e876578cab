// The serial, Pelco-D and VISCA timeouts run on the injected clock: on simulated time a device that
// never answers times out after exactly the configured time on that clock, and the test takes no
// wall time, however long the timeout. The silent device is a real pty with nothing behind it, so
// the real termios path is what waits.
#include <gtest/gtest.h>

#include <chrono>

#include "drivers/common/clock.h"
#include "drivers/pelco_d/pelco_d_driver.h"
#include "drivers/serial/pty.h"
#include "drivers/serial/serial_port.h"
#include "drivers/visca/visca_driver.h"
#include "drivers/visca/visca_transport.h"

namespace ptzcal::drivers {
namespace {

constexpr int64_t kMs = 1000000;

// Wall time of `fn`, in milliseconds.
template <typename F>
int64_t WallMs(F&& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
}

SerialConfig SilentLine(const Pty& pty) {
  SerialConfig c;
  c.path = pty.slave_path();
  c.baud = 9600;
  return c;
}

TEST(SimulatedTime, SerialReadTimesOutOnTheInjectedClock) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty) << pty.error().ToString();
  FakeClock clock(5 * kMs);
  SerialPort port(SilentLine(*pty), SystemSerialIo(), &clock);
  ASSERT_TRUE(port.Open());
  uint8_t buf[16];
  Result<size_t> r;
  const int64_t wall = WallMs([&] { r = port.ReadSome(buf, clock.After(90000)); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_EQ(clock.NowNs(), 5 * kMs + 90000 * kMs) << "the wait ends at the deadline, no sooner, no later";
  EXPECT_LT(wall, 2000) << "a 90 s timeout on simulated time took " << wall << " ms of wall time";
}

TEST(SimulatedTime, SerialReadReturnsWhatIsThereWithoutWaiting) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  FakeClock clock;
  SerialPort port(SilentLine(*pty), SystemSerialIo(), &clock);
  ASSERT_TRUE(port.Open());
  const uint8_t reply[] = {0x90, 0x41, 0xFF};
  ASSERT_EQ(::write(pty->master(), reply, sizeof reply), 3);
  uint8_t buf[16];
  size_t got = 0;
  for (int i = 0; i < 100 && got < 3; ++i) {  // the bytes cross the pty at once, a read may see part
    auto r = port.ReadSome(std::span<uint8_t>(buf + got, sizeof buf - got), clock.After(1000));
    ASSERT_TRUE(r) << r.error().ToString();
    got += *r;
  }
  EXPECT_EQ(got, 3u);
  EXPECT_EQ(clock.NowNs(), 0) << "data already there costs no simulated time";
}

TEST(SimulatedTime, PelcoDQueryRetriesThenTimesOutOnTheInjectedClock) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  FakeClock clock;
  PelcoDOptions o;
  o.serial = SilentLine(*pty);
  o.reply_timeout_ms = 20000;  // a long bound, as on a slow multi-drop bus
  o.query_retries = 2;
  PelcoDDriver driver(o, SystemSerialIo(), &clock);
  ASSERT_TRUE(driver.Open());
  Result<PtzPosition> p;
  const int64_t wall = WallMs([&] { p = driver.Position(); });
  ASSERT_FALSE(p);
  EXPECT_EQ(p.error().code, Errc::kTimeout) << p.error().ToString();
  // Three attempts of 20 s each (plus the writes, which complete at once).
  EXPECT_GE(clock.NowNs(), 3 * 20000 * kMs);
  EXPECT_LT(clock.NowNs(), 3 * 20000 * kMs + 1000 * kMs);
  EXPECT_LT(wall, 2000);
}

TEST(SimulatedTime, ViscaOpenWaitsTheAckTimeoutOnTheInjectedClock) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  FakeClock clock;
  ViscaOptions o;
  o.model = *visca::FindViscaModel("evi-d70");
  o.ack_timeout_ms = 45000;
  ViscaDriver driver(std::make_unique<visca::SerialViscaTransport>(SilentLine(*pty), SystemSerialIo(), &clock), o);
  EXPECT_EQ(&driver.clock(), &clock);
  Result<void> r;
  const int64_t wall = WallMs([&] { r = driver.Open(); });
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout) << r.error().ToString();
  EXPECT_EQ(clock.NowNs(), 45000 * kMs) << "address set waited its ack timeout, on the injected clock";
  EXPECT_LT(wall, 2000);
}

}  // namespace
}  // namespace ptzcal::drivers
