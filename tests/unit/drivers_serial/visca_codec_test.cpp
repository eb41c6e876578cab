// VISCA codec: byte-exact against every test vector of hardware-protocols.md §3.9 (copied here
// as a table), the nibble encodings of §3.4, round trips of every command, inquiry and reply
// type, the zero-speed rule and obs-ptz's transposed IF_Clear (§3.2), the framer, and the VISCA
// over IP header.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <vector>

#include "drivers/visca/visca_codec.h"
#include "drivers/visca/visca_models.h"

namespace ptzcal::drivers::visca {
namespace {

using Bytes = std::vector<uint8_t>;

Bytes Ok(const Result<Packet>& r) {
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().ToString());
  return r ? *r : Bytes{};
}

struct Vector {
  const char* legend;
  Bytes expected;
  Bytes encoded;
};

TEST(ViscaCodecTest, EncodesEveryCommandVectorOfTheProtocolsDoc) {
  auto d70 = *FindViscaModel("evi-d70");
  std::vector<Vector> v = {
      {"address set", {0x88, 0x30, 0x01, 0xFF}, AddressSet()},
      {"IF_Clear broadcast", {0x88, 0x01, 0x00, 0x01, 0xFF}, IfClearBroadcast()},
      {"IF_Clear camera 1", {0x81, 0x01, 0x00, 0x01, 0xFF}, Ok(IfClear(1))},
      {"pan right 18 + tilt up 14", {0x81, 0x01, 0x06, 0x01, 0x18, 0x14, 0x02, 0x01, 0xFF},
       Ok(PanTiltDrive(1, 0x18, 0x14, PanDir::kRight, TiltDir::kUp))},
      {"stop with non-zero speeds", {0x81, 0x01, 0x06, 0x01, 0x0C, 0x0A, 0x03, 0x03, 0xFF}, Ok(PanTiltStop(1, 0x0C, 0x0A))},
      {"absolute +90 / -10 deg on EVI-D70",
       {0x81, 0x01, 0x06, 0x02, 0x18, 0x14, 0x00, 0x04, 0x0B, 0x00, 0x0F, 0x0F, 0x07, 0x0B, 0xFF},
       Ok(PanTiltAbsolute(1, 0x18, 0x14, d70.PanCounts(90.0), d70.TiltCounts(-10.0)))},
      {"home", {0x81, 0x01, 0x06, 0x04, 0xFF}, Ok(PanTiltHome(1))},
      {"zoom direct 4000", {0x81, 0x01, 0x04, 0x47, 0x04, 0x00, 0x00, 0x00, 0xFF}, Ok(ZoomDirect(1, 0x4000))},
      {"zoom position inquiry", {0x81, 0x09, 0x04, 0x47, 0xFF}, Ok(ZoomPositionInquiry(1))},
      {"pan-tilt position inquiry", {0x81, 0x09, 0x06, 0x12, 0xFF}, Ok(PanTiltPositionInquiry(1))},
      {"version inquiry", {0x81, 0x09, 0x00, 0x02, 0xFF}, Ok(VersionInquiry(1))},
      {"cancel socket 1", {0x81, 0x21, 0xFF}, Ok(Cancel(1, 1))},
  };
  for (const auto& x : v) EXPECT_EQ(x.encoded, x.expected) << x.legend;
  EXPECT_EQ(d70.PanCounts(90.0), 0x04B0);
  EXPECT_EQ(d70.TiltCounts(-10.0), -133);  // FF7B
}

TEST(ViscaCodecTest, ZeroSpeedStopOfTheDocIsNeverEncoded) {
  // 81 01 06 01 00 00 03 03 FF is rejected by a BRC-300 (90 60 02 FF): our encoder refuses it...
  EXPECT_FALSE(PanTiltStop(1, 0, 0));
  EXPECT_FALSE(PanTiltDrive(1, 0x18, 0x00, PanDir::kRight, TiltDir::kStop));
  EXPECT_FALSE(PanTiltAbsolute(1, 0, 0x14, 0, 0));
  EXPECT_FALSE(PanTiltRelative(1, 0x18, 0, 0, 0));
  // ...and the camera's answer to it decodes as the syntax error it is.
  auto r = ParseReply(Bytes{0x90, 0x60, 0x02, 0xFF});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, ReplyKind::kError);
  EXPECT_EQ(r->error, ErrorCode::kSyntax);
}

TEST(ViscaCodecTest, TransposedIfClearOfObsPtzIsNotOurs) {
  EXPECT_NE(IfClearBroadcast(), (Bytes{0x88, 0x01, 0x00, 0x10, 0xFF}));
  EXPECT_FALSE(ParseReply(Bytes{0x88, 0x01, 0x00, 0x10, 0xFF}));  // not the IF_Clear echo
  auto echo = ParseReply(Bytes{0x88, 0x01, 0x00, 0x01, 0xFF});
  ASSERT_TRUE(echo);
  EXPECT_EQ(echo->kind, ReplyKind::kIfClearBroadcast);
}

TEST(ViscaCodecTest, DecodesEveryReplyVectorOfTheProtocolsDoc) {
  auto addr = ParseReply(Bytes{0x88, 0x30, 0x02, 0xFF});
  ASSERT_TRUE(addr);
  EXPECT_EQ(addr->kind, ReplyKind::kAddressSet);
  EXPECT_EQ(addr->next_address, 2);

  auto ifc = ParseReply(Bytes{0x90, 0x50, 0xFF});
  ASSERT_TRUE(ifc);
  EXPECT_EQ(ifc->kind, ReplyKind::kCompletion);
  EXPECT_EQ(ifc->socket, 0);
  EXPECT_TRUE(ifc->data.empty());

  auto ack = ParseReply(Bytes{0x90, 0x41, 0xFF});
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->kind, ReplyKind::kAck);
  EXPECT_EQ(ack->socket, 1);
  EXPECT_EQ(ack->sender, 1);
  auto done = ParseReply(Bytes{0x90, 0x51, 0xFF});
  ASSERT_TRUE(done);
  EXPECT_EQ(done->kind, ReplyKind::kCompletion);
  EXPECT_EQ(done->socket, 1);

  auto zoom = ParseReply(Bytes{0x90, 0x50, 0x04, 0x00, 0x00, 0x00, 0xFF});
  ASSERT_TRUE(zoom);
  EXPECT_EQ(*DecodeZoomPosition(*zoom), 0x4000);

  auto pt = ParseReply(Bytes{0x90, 0x50, 0x00, 0x04, 0x0B, 0x00, 0x0F, 0x0F, 0x07, 0x0B, 0xFF});
  ASSERT_TRUE(pt);
  auto pos = DecodePanTiltPosition(*pt);
  ASSERT_TRUE(pos);
  EXPECT_EQ(pos->pan, 0x04B0);
  EXPECT_EQ(pos->tilt, -133);

  auto ver = ParseReply(Bytes{0x90, 0x50, 0x00, 0x20, 0x04, 0x0E, 0x01, 0x00, 0x02, 0xFF});
  ASSERT_TRUE(ver);
  auto v = DecodeVersion(*ver);
  ASSERT_TRUE(v);
  EXPECT_EQ(v->vendor, 0x0020);
  EXPECT_EQ(v->sockets, 2);

  auto cancelled = ParseReply(Bytes{0x90, 0x61, 0x04, 0xFF});
  ASSERT_TRUE(cancelled);
  EXPECT_EQ(cancelled->kind, ReplyKind::kError);
  EXPECT_EQ(cancelled->socket, 1);
  EXPECT_EQ(cancelled->error, ErrorCode::kCancelled);
  auto nosock = ParseReply(Bytes{0x90, 0x61, 0x05, 0xFF});
  ASSERT_TRUE(nosock);
  EXPECT_EQ(nosock->error, ErrorCode::kNoSocket);
}

TEST(ViscaCodecTest, RoundTripsEveryErrorReplyAndSocket) {
  for (ErrorCode e : {ErrorCode::kMessageLength, ErrorCode::kSyntax, ErrorCode::kBufferFull, ErrorCode::kCancelled,
                      ErrorCode::kNoSocket, ErrorCode::kNotExecutable})
    for (int sender = 1; sender <= 7; ++sender)
      for (int socket = 0; socket <= 2; ++socket) {
        auto r = ParseReply(EncodeError(sender, socket, e));
        ASSERT_TRUE(r);
        EXPECT_EQ(r->kind, ReplyKind::kError);
        EXPECT_EQ(r->error, e);
        EXPECT_EQ(r->sender, sender);
        EXPECT_EQ(r->socket, socket);
      }
  for (int sender = 1; sender <= 7; ++sender) {
    for (int socket = 1; socket <= 2; ++socket) {
      EXPECT_EQ(ParseReply(EncodeAck(sender, socket))->kind, ReplyKind::kAck);
      EXPECT_EQ(ParseReply(EncodeCompletion(sender, socket))->socket, socket);
    }
    EXPECT_EQ(ParseReply(EncodeNetworkChange(sender))->kind, ReplyKind::kNetworkChange);
  }
  // Malformed replies.
  EXPECT_FALSE(ParseReply(Bytes{0x90, 0x43, 0xFF}));         // ACK for socket 3
  EXPECT_FALSE(ParseReply(Bytes{0x90, 0x61, 0x07, 0xFF}));   // unknown error code
  EXPECT_FALSE(ParseReply(Bytes{0x90, 0x51, 0x01, 0xFF}));   // data from a command socket
  EXPECT_FALSE(ParseReply(Bytes{0x81, 0x41, 0xFF}));         // a command header
  EXPECT_FALSE(ParseReply(Bytes{0x90, 0x41}));               // unterminated
  EXPECT_FALSE(ParseReply(Bytes{0x90, 0x60, 0xFF}));         // error without code
}

TEST(ViscaCodecTest, NibbleEncodingsOfTheProtocolsDoc) {
  struct {
    int32_t value;
    Bytes nibbles;
  } cases[] = {{0x04B0, {0x00, 0x04, 0x0B, 0x00}}, {-133, {0x0F, 0x0F, 0x07, 0x0B}},
               {0x4000, {0x04, 0x00, 0x00, 0x00}}, {0x7AC0, {0x07, 0x0A, 0x0C, 0x00}},
               {-2267, {0x0F, 0x07, 0x02, 0x05}}};  // EVI-D70 F725 = -170 deg
  for (const auto& c : cases) {
    Packet p;
    AppendNibbles(p, c.value, 4);
    EXPECT_EQ(p, c.nibbles) << c.value;
    EXPECT_EQ(DecodeNibbles(c.nibbles, true), c.value);
  }
  // Five nibbles (BRC-H700 pan): 0x08A58 left end, 0xF75A8 right end = -35416.
  Packet p5;
  AppendNibbles(p5, -35416, 5);
  EXPECT_EQ(p5, (Bytes{0x0F, 0x07, 0x05, 0x0A, 0x08}));
  EXPECT_EQ(DecodeNibbles(Bytes{0x00, 0x08, 0x0A, 0x05, 0x08}, true), 0x08A58);
}

TEST(ViscaCodecTest, PositionReplyParsedByLength) {
  // 11 bytes: 4+4 nibbles; 12 bytes: 5+4 (BRC-300). The same digits give different values.
  auto four = ParseReply(EncodePanTiltPosition(1, -2267, 1200));
  ASSERT_TRUE(four);
  EXPECT_EQ(four->data.size(), 8u);
  EXPECT_EQ(DecodePanTiltPosition(*four)->pan, -2267);
  EXPECT_EQ(DecodePanTiltPosition(*four)->tilt, 1200);
  Layout brc{5, 4, true};
  auto five = ParseReply(EncodePanTiltPosition(1, -35416, 0x493D, brc));
  ASSERT_TRUE(five);
  EXPECT_EQ(five->data.size(), 9u);
  EXPECT_EQ(DecodePanTiltPosition(*five)->pan, -35416);
  EXPECT_EQ(DecodePanTiltPosition(*five)->tilt, 0x493D);
  auto odd = ParseReply(Bytes{0x90, 0x50, 0x01, 0x02, 0x03, 0xFF});
  ASSERT_TRUE(odd);
  EXPECT_FALSE(DecodePanTiltPosition(*odd));
}

TEST(ViscaCodecTest, EveryCommandAndInquiryIsWellFormed) {
  std::vector<Result<Packet>> all = {
      IfClear(3), Cancel(3, 2), PowerOn(3), PowerOff(3), PanTiltDrive(3, 1, 1, PanDir::kLeft, TiltDir::kDown),
      PanTiltStop(3, 1, 1), PanTiltAbsolute(3, 1, 1, -1, 1), PanTiltRelative(3, 1, 1, 100, -100),
      PanTiltAbsolute(3, 1, 1, -35416, 100, Layout{5, 4, true}), PanTiltHome(3), PanTiltReset(3),
      PanTiltLimitSet(3, true, 100, 100), PanTiltLimitClear(3, false), ZoomStop(3), ZoomTele(3), ZoomWide(3),
      ZoomTele(3, 7), ZoomWide(3, 0), ZoomDirect(3, 0x7AC0), FocusStop(3), FocusFar(3), FocusNear(3, 5),
      FocusDirect(3, 0x1234), FocusAuto(3, true), FocusAuto(3, false), FocusOnePush(3), MemoryReset(3, 0),
      MemorySet(3, 15), MemoryRecall(3, 7), VersionInquiry(3), ZoomPositionInquiry(3), PanTiltPositionInquiry(3),
      PanTiltMaxSpeedInquiry(3), PanTiltStatusInquiry(3), FocusModeInquiry(3), PowerInquiry(3)};
  for (const auto& r : all) {
    ASSERT_TRUE(r) << r.error().ToString();
    const Packet& p = *r;
    EXPECT_EQ(p.front(), 0x83);
    EXPECT_EQ(p.back(), 0xFF);
    EXPECT_LE(p.size(), kMaxPacket);
    for (size_t i = 1; i + 1 < p.size(); ++i) EXPECT_LT(p[i], 0x80) << "protocol bytes stay below 0x80";
    Framer f;
    f.Feed(p);
    auto got = f.Next();
    ASSERT_TRUE(got);
    EXPECT_EQ(got->bytes, p);
  }
  EXPECT_EQ(Ok(PanTiltLimitClear(1, true)),
            (Bytes{0x81, 0x01, 0x06, 0x07, 0x01, 0x01, 0x07, 0x0F, 0x0F, 0x0F, 0x07, 0x0F, 0x0F, 0x0F, 0xFF}));
  EXPECT_EQ(Ok(ZoomTele(1, 3)), (Bytes{0x81, 0x01, 0x04, 0x07, 0x23, 0xFF}));
  EXPECT_EQ(Ok(MemoryRecall(1, 5)), (Bytes{0x81, 0x01, 0x04, 0x3F, 0x02, 0x05, 0xFF}));
  EXPECT_TRUE(IsInquiry(Ok(PowerInquiry(1))));
  EXPECT_FALSE(IsInquiry(Ok(PowerOn(1))));
}

TEST(ViscaCodecTest, RefusesInvalidArguments) {
  EXPECT_FALSE(IfClear(0));
  EXPECT_FALSE(IfClear(8));
  EXPECT_FALSE(Cancel(1, 3));
  EXPECT_FALSE(ZoomTele(1, 8));
  EXPECT_FALSE(MemorySet(1, 16));
  EXPECT_FALSE(PanTiltAbsolute(1, 1, 1, 40000, 0));            // does not fit 4 nibbles
  EXPECT_TRUE(PanTiltAbsolute(1, 1, 1, 40000, 0, Layout{5, 4, false}));
  EXPECT_FALSE(PanTiltDrive(1, 0x19, 1, PanDir::kLeft, TiltDir::kUp));
}

TEST(ViscaCodecTest, FramerSkipsGarbageAndRestartsAtAHeader) {
  Bytes stream = {0x00, 0x13, 0xFF, 0x90, 0x41};  // garbage, a lone FF, a truncated ACK
  Bytes ack = {0x90, 0x51, 0xFF};
  stream.insert(stream.end(), ack.begin(), ack.end());
  Framer f;
  f.Feed(stream);
  auto p = f.Next();
  ASSERT_TRUE(p);
  EXPECT_EQ(p->bytes, ack);
  EXPECT_EQ(p->offset, 5u);
  EXPECT_FALSE(f.Next());
  // Too long without a terminator: dropped, the next packet still found.
  Framer g;
  Bytes longp(20, 0x01);
  longp[0] = 0x90;
  g.Feed(longp);
  g.Feed(ack);
  auto q = g.Next();
  ASSERT_TRUE(q);
  EXPECT_EQ(q->bytes, ack);
}

TEST(ViscaCodecTest, IpVectorsOfTheProtocolsDoc) {
  struct {
    const char* legend;
    Bytes datagram;
    IpPacket packet;
  } v[] = {
      {"RESET seq 0", {0x02, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00, 0x01}, IpReset(0)},
      {"IF_Clear seq 1", {0x01, 0x00, 0x00, 0x05, 0x00, 0x00, 0x00, 0x01, 0x81, 0x01, 0x00, 0x01, 0xFF},
       {IpType::kCommand, 1, Ok(IfClear(1))}},
      {"stop (zero speeds) seq 2",
       {0x01, 0x00, 0x00, 0x09, 0x00, 0x00, 0x00, 0x02, 0x81, 0x01, 0x06, 0x01, 0x00, 0x00, 0x03, 0x03, 0xFF},
       {IpType::kCommand, 2, {0x81, 0x01, 0x06, 0x01, 0x00, 0x00, 0x03, 0x03, 0xFF}}},
      {"inquiry seq 3", {0x01, 0x10, 0x00, 0x05, 0x00, 0x00, 0x00, 0x03, 0x81, 0x09, 0x06, 0x12, 0xFF},
       {IpType::kInquiry, 3, Ok(PanTiltPositionInquiry(1))}},
      {"reply ACK seq 2", {0x01, 0x11, 0x00, 0x03, 0x00, 0x00, 0x00, 0x02, 0x90, 0x41, 0xFF},
       {IpType::kReply, 2, EncodeAck(1, 1)}},
  };
  for (const auto& x : v) {
    auto enc = EncodeIp(x.packet);
    ASSERT_TRUE(enc) << x.legend;
    EXPECT_EQ(*enc, x.datagram) << x.legend;
    auto dec = DecodeIp(x.datagram);
    ASSERT_TRUE(dec) << x.legend;
    EXPECT_EQ(*dec, x.packet) << x.legend;
  }
  // The wrapped zero-speed stop of the obs-ptz trace is a valid datagram, but not what we send:
  // the driver's stop always carries non-zero speeds (checked in the driver tests).
  EXPECT_FALSE(PanTiltStop(1, 0, 0));
  Bytes bad_len = {0x01, 0x00, 0x00, 0x06, 0x00, 0x00, 0x00, 0x01, 0x81, 0x01, 0x00, 0x01, 0xFF};
  EXPECT_FALSE(DecodeIp(bad_len));
  Bytes bad_type = {0x07, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x01, 0x01};
  EXPECT_FALSE(DecodeIp(bad_type));
  EXPECT_FALSE(EncodeIp(IpPacket{IpType::kCommand, 1, Bytes(17, 0x01)}));
  auto big = EncodeIp(IpPacket{IpType::kCommand, 0xFFFFFFFFu, {0x81, 0xFF}});
  ASSERT_TRUE(big);
  EXPECT_EQ(DecodeIp(*big)->sequence, 0xFFFFFFFFu);
}

TEST(ViscaCodecTest, ModelTablesMatchThePublishedReferenceValues) {
  auto d70 = *FindViscaModel("evi-d70");
  EXPECT_EQ(d70.PanCounts(10.0), 0x0085);   // manual table: +10 deg = 0085
  EXPECT_EQ(d70.PanCounts(0.075), 0x0001);
  EXPECT_NEAR(d70.PanDeg(-2267), -170.0, 0.05);  // F725
  EXPECT_NEAR(d70.TiltDeg(-400), -30.0, 1e-9);   // FE70
  EXPECT_EQ(d70.zoom_max, 0x7AC0);
  auto brc = *FindViscaModel("brc-h700");
  EXPECT_EQ(brc.layout.pan_nibbles, 5);
  EXPECT_EQ(brc.PanCounts(170.0), -35416);  // positive counts are at the LEFT end
  EXPECT_NEAR(brc.PanDeg(0x08A58), -170.0, 1e-9);
  auto ptzo = *FindViscaModel("ptzoptics");
  EXPECT_EQ(ptzo.PanCounts(170.0), 0x2200);
  EXPECT_FALSE(FindViscaModel("no-such-camera"));
  EXPECT_FALSE(d70.Magnification(0x1000)) << "no curve is in our sources; must say so, not invent one";
}

}  // namespace
}  // namespace ptzcal::drivers::visca
