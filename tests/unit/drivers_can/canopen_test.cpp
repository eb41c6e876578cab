// CanOpenMaster against a scripted peer on FakeCanIo's bus end. The frames are the vectors of
// hardware-protocols.md sections 4.3-4.5 (canopen's test suite and the CiA 301 layout), written
// out here, not produced by the code under test.
#include "drivers/can/canopen.h"

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <thread>
#include <vector>

#include "tests/support/can/fake_can_io.h"

namespace ptzcal::drivers {
namespace {

using testing::FakeCanIo;

struct Step {
  std::string expect;            // candump text of the frame the master must send; "" = none
  std::vector<can_frame> reply;  // written after it arrives
};

// Plays steps on the bus end: each expected frame must arrive (within 2 s) exactly as written,
// else the peer stops answering, so the master under test times out and the test fails.
class ScriptedPeer {
 public:
  ScriptedPeer(int fd, std::vector<Step> steps) : fd_(fd), steps_(std::move(steps)) {
    thread_ = std::thread([this] { Run(); });
  }
  ~ScriptedPeer() { Join(); }
  void Join() {
    if (thread_.joinable()) thread_.join();
  }
  // Joins; true when every expected frame came as written. The frames seen are in seen.
  ::testing::AssertionResult Finish() {
    Join();
    if (matched_ == steps_.size()) return ::testing::AssertionSuccess();
    auto r = ::testing::AssertionFailure() << "step " << matched_ << " expected '" << steps_[matched_].expect << "', saw:";
    for (const auto& f : seen) r << " '" << f << "'";
    return r;
  }
  std::vector<std::string> seen;

 private:
  void Run() {
    for (const Step& s : steps_) {
      if (!s.expect.empty()) {
        pollfd pfd{fd_, POLLIN, 0};
        if (::poll(&pfd, 1, 2000) != 1) return;
        can_frame f{};
        if (::recv(fd_, &f, sizeof(f), 0) != 16) return;
        seen.push_back(FormatFrame(f));
        if (seen.back() != s.expect) return;
      }
      for (const can_frame& r : s.reply) (void)!::write(fd_, &r, sizeof(r));
      ++matched_;
    }
  }
  size_t matched_ = 0;
  int fd_;
  std::vector<Step> steps_;
  std::thread thread_;
};

class DriversCanOpenTest : public ::testing::Test {
 protected:
  DriversCanOpenTest() {
    CanPortOptions o;
    o.interface = io_.InterfaceName();
    port_ = std::make_unique<CanPort>(o, &io_);
  }
  void SetUp() override { ASSERT_TRUE(port_->Open()); }

  FakeCanIo io_;
  std::unique_ptr<CanPort> port_;
};

TEST_F(DriversCanOpenTest, NmtFrames) {
  CanOpenMaster master(port_.get());
  {
    ScriptedPeer peer(io_.BusFd(), {{"000 [2] 01 05", {}}, {"000 [2] 81 00", {}}, {"000 [2] 80 05", {}}});
    ASSERT_TRUE(master.SendNmt(NmtCommand::kStart, 5));
    ASSERT_TRUE(master.SendNmt(NmtCommand::kResetNode, 0));
    ASSERT_TRUE(master.SendNmt(NmtCommand::kEnterPreOperational, 5));
    EXPECT_TRUE(peer.Finish());
  }
  auto bad = master.SendNmt(NmtCommand::kStart, 200);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, Errc::kInvalidArgument);
}

TEST_F(DriversCanOpenTest, ExpeditedUploadOfVendorId) {
  CanOpenMaster master(port_.get());
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 40 18 10 01 00 00 00 00", {MakeFrame(0x582, {0x43, 0x18, 0x10, 0x01, 0x04, 0, 0, 0})}}});
  auto v = master.SdoUpload(2, 0x1018, 1, 300);
  ASSERT_TRUE(v) << v.error().ToString();
  EXPECT_EQ(*v, 4u);
  EXPECT_TRUE(peer.Finish());
}

TEST_F(DriversCanOpenTest, ShortAndSizeNotIndicatedUploads) {
  CanOpenMaster master(port_.get());
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 40 00 14 02 00 00 00 00", {MakeFrame(0x582, {0x4F, 0x00, 0x14, 0x02, 0xFE})}},
                                  {"602 [8] 40 00 14 02 00 00 00 00",
                                   {MakeFrame(0x582, {0x42, 0x00, 0x14, 0x02, 0xFE, 0x00, 0x00, 0x00})}}});
  auto a = master.SdoUpload(2, 0x1400, 2, 300);
  ASSERT_TRUE(a) << a.error().ToString();
  EXPECT_EQ(*a, 0xFEu);
  auto b = master.SdoUpload(2, 0x1400, 2, 300);
  ASSERT_TRUE(b) << b.error().ToString();
  EXPECT_EQ(*b, 0xFEu);
  EXPECT_TRUE(peer.Finish());
}

TEST_F(DriversCanOpenTest, ExpeditedDownloadOfHeartbeatTime) {
  CanOpenMaster master(port_.get());
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 2B 17 10 00 A0 0F 00 00", {MakeFrame(0x582, {0x60, 0x17, 0x10, 0x00, 0, 0, 0, 0})}},
                                  {"605 [8] 2F 60 60 00 01 00 00 00", {MakeFrame(0x585, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0})}},
                                  {"605 [8] 23 7A 60 00 78 EC FF FF", {MakeFrame(0x585, {0x60, 0x7A, 0x60, 0x00, 0, 0, 0, 0})}}});
  ASSERT_TRUE(master.SdoDownload(2, 0x1017, 0, 4000, 2, 300));
  ASSERT_TRUE(master.SdoDownload(5, 0x6060, 0, 1, 1, 300));
  ASSERT_TRUE(master.SdoDownload(5, 0x607A, 0, static_cast<uint32_t>(-5000), 4, 300));
  EXPECT_TRUE(peer.Finish());
}

TEST_F(DriversCanOpenTest, AbortIsReportedWithItsCode) {
  CanOpenMaster master(port_.get());
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 40 18 10 01 00 00 00 00",
                                   {MakeFrame(0x582, {0x80, 0x18, 0x10, 0x01, 0x11, 0x00, 0x09, 0x06})}}});
  auto v = master.SdoUpload(2, 0x1018, 1, 300);
  ASSERT_FALSE(v);
  EXPECT_EQ(v.error().code, Errc::kDeviceError);
  EXPECT_NE(v.error().message.find("0x06090011"), std::string::npos) << v.error().message;
  EXPECT_NE(v.error().message.find("sub-index does not exist"), std::string::npos);
  EXPECT_EQ(master.LastAbortCode(2), 0x06090011u);
  EXPECT_TRUE(peer.Finish());
}

TEST_F(DriversCanOpenTest, TimeoutSendsAnAbort) {
  CanOpenMaster master(port_.get());
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 40 41 60 00 00 00 00 00", {}}, {"602 [8] 80 41 60 00 00 00 04 05", {}}});
  auto v = master.SdoUpload(2, 0x6041, 0, 40);
  ASSERT_FALSE(v);
  EXPECT_EQ(v.error().code, Errc::kTimeout);
  EXPECT_NE(v.error().message.find("0x05040000"), std::string::npos);
  EXPECT_TRUE(peer.Finish());  // the abort frame went out
}

TEST_F(DriversCanOpenTest, StaleAndForeignRepliesAreNotTakenForTheAnswer) {
  CanOpenMaster master(port_.get());
  // A late reply to an earlier request is queued before the new one is sent; then the server
  // answers a different object first (a stale answer), then the right one.
  const can_frame stale = MakeFrame(0x582, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x06, 0, 0});
  ASSERT_EQ(::write(io_.BusFd(), &stale, sizeof(stale)), 16);
  ScriptedPeer peer(io_.BusFd(), {{"602 [8] 40 64 60 00 00 00 00 00",
                                   {MakeFrame(0x582, {0x4B, 0x41, 0x60, 0x00, 0x27, 0x02, 0, 0}),
                                    MakeFrame(0x582, {0x43, 0x64, 0x60, 0x00, 0xA0, 0x86, 0x01, 0x00})}}});
  auto v = master.SdoUpload(2, 0x6064, 0, 300);
  ASSERT_TRUE(v) << v.error().ToString();
  EXPECT_EQ(*v, 100000u);
  EXPECT_TRUE(peer.Finish());
}

TEST_F(DriversCanOpenTest, EmcyDecoding) {
  // canopen's test_emcy vector: 081 [8] 01 20 02 00 01 02 03 04.
  auto m = DecodeEmcy(MakeFrame(0x081, {0x01, 0x20, 0x02, 0x00, 0x01, 0x02, 0x03, 0x04}));
  ASSERT_TRUE(m);
  EXPECT_EQ(m->node, 1);
  EXPECT_EQ(m->code, 0x2001);
  EXPECT_EQ(m->error_register, 0x02);
  EXPECT_EQ(m->data, (std::array<uint8_t, 5>{0x00, 0x01, 0x02, 0x03, 0x04}));
  EXPECT_EQ(DescribeEmcyCode(0x2001), "current");
  EXPECT_EQ(DescribeEmcyCode(0x4210), "temperature");
  EXPECT_FALSE(DecodeEmcy(MakeFrame(0x080, {0x01, 0x20, 0x02})));  // SYNC, not EMCY
  EXPECT_FALSE(DecodeEmcy(MakeFrame(0x185, {0x01, 0x20, 0x02})));

  // Received while waiting for something else, it is kept.
  CanOpenMaster master(port_.get());
  const can_frame emcy = MakeFrame(0x085, {0x10, 0x43, 0x08, 0, 0, 0, 0, 0});
  ASSERT_EQ(::write(io_.BusFd(), &emcy, sizeof(emcy)), 16);
  ASSERT_TRUE(master.Pump(20));
  ASSERT_TRUE(master.LastEmcy(5));
  EXPECT_EQ(master.LastEmcy(5)->code, 0x4310);
  EXPECT_EQ(master.TakeEmcy().size(), 1u);
  EXPECT_TRUE(master.TakeEmcy().empty());
}

TEST_F(DriversCanOpenTest, HeartbeatConsumer) {
  CanOpenMaster master(port_.get());
  master.WatchHeartbeat(5, 60);
  const can_frame boot = MakeFrame(0x705, {0x00});
  const can_frame oper = MakeFrame(0x705, {0x85});  // toggle bit 7 set: masked off
  ASSERT_EQ(::write(io_.BusFd(), &boot, sizeof(boot)), 16);
  ASSERT_TRUE(master.WaitForBootUp(5, 200));
  ASSERT_EQ(::write(io_.BusFd(), &oper, sizeof(oper)), 16);
  ASSERT_TRUE(master.Pump(10));
  EXPECT_EQ(master.State(5), NmtState::kOperational);
  EXPECT_TRUE(master.CheckHeartbeat(5));
  // Silence for longer than the limit: gone, with the heartbeat error code.
  ASSERT_TRUE(master.Pump(120));
  auto r = master.CheckHeartbeat(5);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  EXPECT_NE(r.error().message.find("node 5"), std::string::npos);
  EXPECT_NE(r.error().message.find("0x8130"), std::string::npos);
  // An unwatched node is never reported.
  EXPECT_TRUE(master.CheckHeartbeat(9));
  auto boot_wait = master.WaitForBootUp(9, 20);
  ASSERT_FALSE(boot_wait);
  EXPECT_EQ(boot_wait.error().code, Errc::kTimeout);
}

TEST_F(DriversCanOpenTest, AbortTextsForEveryListedCode) {
  for (uint32_t code : {0x05030000u, 0x05040000u, 0x05040001u, 0x06010002u, 0x06020000u, 0x06070010u, 0x06090011u,
                        0x06090030u, 0x08000022u})
    EXPECT_NE(DescribeSdoAbort(code), "unknown abort code") << std::hex << code;
  EXPECT_EQ(DescribeSdoAbort(0x12345678), "unknown abort code");
}

}  // namespace
}  // namespace ptzcal::drivers
