// CanPort on FakeCanIo: filters, error frames and their decoding, ENOBUFS back-pressure, bounded
// waits. Frames are written to and read from the bus end of the socketpair directly.
#include "drivers/can/can_port.h"

#include <gtest/gtest.h>
#include <linux/can/error.h>
#include <sys/socket.h>
#include <unistd.h>

#include "tests/support/can/fake_can_io.h"

namespace ptzcal::drivers {
namespace {

using testing::FakeCanIo;

void BusWrite(FakeCanIo& io, const can_frame& f) { ASSERT_EQ(::write(io.BusFd(), &f, sizeof(f)), 16); }

can_frame BusRead(FakeCanIo& io) {
  can_frame f{};
  EXPECT_EQ(::recv(io.BusFd(), &f, sizeof(f), MSG_DONTWAIT), 16);
  return f;
}

CanPortOptions Options(FakeCanIo& io) {
  CanPortOptions o;
  o.interface = io.InterfaceName();
  return o;
}

TEST(DriversCanFrameTest, StructLayoutIsTheKernels) {
  // hardware-protocols.md 4.1: CAN_MTU 16, data at offset 8.
  EXPECT_EQ(sizeof(can_frame), 16u);
  EXPECT_EQ(offsetof(can_frame, data), 8u);
  EXPECT_EQ(FormatFrame(MakeFrame(0x605, {0x2B, 0x40, 0x60, 0x00, 0x06, 0x00, 0x00, 0x00})),
            "605 [8] 2B 40 60 00 06 00 00 00");
  EXPECT_EQ(FormatFrame(MakeFrame(0x705, {0x05})), "705 [1] 05");
}

TEST(DriversCanErrorFrameTest, DecodesTheClasses) {
  can_frame f = MakeFrame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0});
  auto e = DecodeErrorFrame(f);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->bus_off);
  EXPECT_FALSE(e->no_ack);
  EXPECT_NE(e->description.find("bus-off"), std::string::npos);

  f = MakeFrame(CAN_ERR_FLAG | CAN_ERR_ACK | CAN_ERR_CRTL, {0, CAN_ERR_CRTL_TX_PASSIVE, 0, 0, 0, 0, 0, 0});
  e = DecodeErrorFrame(f);
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->no_ack);
  EXPECT_TRUE(e->error_passive);
  EXPECT_EQ(e->controller, CAN_ERR_CRTL_TX_PASSIVE);
  EXPECT_NE(e->description.find("no ACK"), std::string::npos);
  EXPECT_NE(e->description.find("TX-passive"), std::string::npos);

  EXPECT_FALSE(DecodeErrorFrame(MakeFrame(0x705, {0x05})));
}

TEST(DriversCanPortTest, OpenSetsFiltersAndErrorMask) {
  FakeCanIo io;
  CanPortOptions o = Options(io);
  o.filters = {{0x585, CAN_SFF_MASK}, {0x705, CAN_SFF_MASK}};
  CanPort port(o, &io);
  ASSERT_TRUE(port.Open());
  EXPECT_EQ(io.OpenSockets(), 1);
  ASSERT_EQ(io.Filters().size(), 2u);
  EXPECT_EQ(io.Filters()[1].can_id, 0x705u);
  EXPECT_EQ(io.ErrorMask() & CAN_ERR_BUSOFF, CAN_ERR_BUSOFF);
  EXPECT_EQ(io.ErrorMask() & CAN_ERR_ACK, CAN_ERR_ACK);
  EXPECT_EQ(io.ErrorMask() & CAN_ERR_BUSERROR, 0u);  // may flood: off by default

  // Only the filtered identifiers arrive.
  BusWrite(io, MakeFrame(0x123, {1}));
  BusWrite(io, MakeFrame(0x705, {0x05}));
  auto f = port.Receive(100);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->can_id, 0x705u);
  auto none = port.Receive(10);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, Errc::kTimeout);
  port.Close();
  EXPECT_EQ(io.OpenSockets(), 0);
}

TEST(DriversCanPortTest, SendWritesOneRecord) {
  FakeCanIo io;
  CanPort port(Options(io), &io);
  ASSERT_TRUE(port.Open());
  ASSERT_TRUE(port.Send(MakeFrame(0x000, {0x01, 0x05}), 50));
  const can_frame f = BusRead(io);
  EXPECT_EQ(FormatFrame(f), "000 [2] 01 05");
  EXPECT_EQ(port.Stats().tx_frames, 1u);
}

TEST(DriversCanPortTest, EnobufsIsRetriedWithBackoff) {
  FakeCanIo io;
  CanPort port(Options(io), &io);
  ASSERT_TRUE(port.Open());
  io.FailWrites(3, ENOBUFS);
  ASSERT_TRUE(port.Send(MakeFrame(0x605, {0x40, 0x41, 0x60, 0, 0, 0, 0, 0}), 200));
  EXPECT_EQ(io.FailedWrites(), 3);
  EXPECT_EQ(port.Stats().tx_retries, 3u);
  EXPECT_EQ(BusRead(io).can_id, 0x605u);
}

TEST(DriversCanPortTest, PermanentlyFullQueueGivesBusyWithinTheTimeout) {
  FakeCanIo io;
  CanPort port(Options(io), &io);
  ASSERT_TRUE(port.Open());
  io.FailWrites(1 << 30, ENOBUFS);
  auto r = port.Send(MakeFrame(0x605, {0}), 30);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kBusy);
  EXPECT_EQ(r.error().sys_errno, ENOBUFS);
  EXPECT_GT(port.Stats().tx_retries, 1u);
}

TEST(DriversCanPortTest, ErrorFramesAreCountedAndBusOffIsDeviceGone) {
  FakeCanIo io;
  CanPort port(Options(io), &io);
  ASSERT_TRUE(port.Open());
  BusWrite(io, MakeFrame(CAN_ERR_FLAG | CAN_ERR_ACK, {0, 0, 0, 0, 0, 0, 0, 0}));
  BusWrite(io, MakeFrame(0x705, {0x05}));
  auto f = port.Receive(100);
  ASSERT_TRUE(f);  // the no-ACK frame was decoded on the way, not returned
  EXPECT_EQ(f->can_id, 0x705u);
  EXPECT_EQ(port.Stats().no_ack, 1u);
  ASSERT_TRUE(port.LastBusError());
  EXPECT_TRUE(port.LastBusError()->no_ack);

  BusWrite(io, MakeFrame(CAN_ERR_FLAG | CAN_ERR_BUSOFF, {0, 0, 0, 0, 0, 0, 0, 0}));
  auto gone = port.Receive(100);
  ASSERT_FALSE(gone);
  EXPECT_EQ(gone.error().code, Errc::kDeviceGone);
  EXPECT_NE(gone.error().message.find("bus-off"), std::string::npos);
  EXPECT_EQ(port.Stats().bus_off, 1u);
}

TEST(DriversCanPortTest, ExtendedAndRtrFramesAreIgnored) {
  FakeCanIo io;
  CanPort port(Options(io), &io);
  ASSERT_TRUE(port.Open());
  BusWrite(io, MakeFrame(CAN_EFF_FLAG | 0x705, {0x05}));
  BusWrite(io, MakeFrame(CAN_RTR_FLAG | 0x705, {}));
  BusWrite(io, MakeFrame(0x185, {1, 2}));
  auto f = port.Receive(100);
  ASSERT_TRUE(f);
  EXPECT_EQ(f->can_id, 0x185u);
  EXPECT_EQ(port.Stats().ignored_frames, 2u);
}

TEST(DriversCanPortTest, OpenErrorsAreClear) {
  FakeCanIo io;
  CanPortOptions o = Options(io);
  o.interface = "can9";
  CanPort port(o, &io);
  auto r = port.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  EXPECT_NE(r.error().message.find("can9"), std::string::npos);
  EXPECT_EQ(io.OpenSockets(), 0);

  CanPort closed(Options(io), &io);
  auto s = closed.Send(MakeFrame(0, {}), 10);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, Errc::kNotOpen);
}

TEST(DriversCanPortTest, SystemSocketCanOnThisHost) {
  // On a kernel without SocketCAN the error must say so; with it, an absent interface is named.
  CanPortOptions o;
  o.interface = "ptzcal-no-such-can";
  CanPort port(o);
  auto r = port.Open();
  ASSERT_FALSE(r);
  if (r.error().sys_errno == EAFNOSUPPORT) {
    EXPECT_EQ(r.error().code, Errc::kNotSupported);
    EXPECT_NE(r.error().message.find("SocketCAN"), std::string::npos);
  } else {
    EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  }
}

}  // namespace
}  // namespace ptzcal::drivers
