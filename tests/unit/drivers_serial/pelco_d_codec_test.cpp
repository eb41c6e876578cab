// Pelco-D codec: byte-exact against every test vector of hardware-protocols.md §2.8 (copied here
// as a table, gpsd test_packet.c style), round trips of every command and reply type, checksum
// and resynchronisation rules of §2.9, and obs-ptz's modulo-100 checksum bug of §2.10.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "drivers/pelco_d/pelco_d_codec.h"

namespace ptzcal::drivers::pelco_d {
namespace {

using Bytes = std::vector<uint8_t>;

Bytes B(const Frame& f) {
  auto a = f.Bytes();
  return Bytes(a.begin(), a.end());
}

template <typename T>
Bytes B(const Result<T>& r) {
  EXPECT_TRUE(r.has_value()) << (r ? "" : r.error().ToString());
  return r ? B(*r) : Bytes{};
}

struct Vector {
  const char* legend;
  Bytes expected;
  Bytes encoded;
};

// §2.8, every row. Each encoded frame comes from the codec's named encoder for that meaning.
std::vector<Vector> Vectors() {
  return {
      {"stop, address 1", {0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x01}, B(Stop(1))},
      {"pan right 0x20", {0xFF, 0x01, 0x00, 0x02, 0x20, 0x00, 0x23}, B(EncodeDrive(1, {.pan = 1, .pan_speed = 0x20}))},
      {"pan left 0x20", {0xFF, 0x01, 0x00, 0x04, 0x20, 0x00, 0x25}, B(EncodeDrive(1, {.pan = -1, .pan_speed = 0x20}))},
      {"pan left 0x20 addr 2", {0xFF, 0x02, 0x00, 0x04, 0x20, 0x00, 0x26}, B(EncodeDrive(2, {.pan = -1, .pan_speed = 0x20}))},
      {"tilt up 0x12", {0xFF, 0x01, 0x00, 0x08, 0x00, 0x12, 0x1B}, B(EncodeDrive(1, {.tilt = 1, .tilt_speed = 0x12}))},
      {"tilt down 0x30", {0xFF, 0x01, 0x00, 0x10, 0x00, 0x30, 0x41}, B(EncodeDrive(1, {.tilt = -1, .tilt_speed = 0x30}))},
      {"tilt up max", {0xFF, 0x01, 0x00, 0x08, 0x00, 0x3F, 0x48}, B(EncodeDrive(1, {.tilt = 1, .tilt_speed = 0x3F}))},
      {"tilt down max", {0xFF, 0x01, 0x00, 0x10, 0x00, 0x3F, 0x50}, B(EncodeDrive(1, {.tilt = -1, .tilt_speed = 0x3F}))},
      {"down-right 3F 3F (obs-ptz sent 2D)", {0xFF, 0x01, 0x00, 0x12, 0x3F, 0x3F, 0x91},
       B(EncodeDrive(1, {.pan = 1, .tilt = -1, .pan_speed = 0x3F, .tilt_speed = 0x3F}))},
      {"zoom tele", {0xFF, 0x01, 0x00, 0x20, 0x00, 0x00, 0x21}, B(EncodeDrive(1, {.zoom = 1}))},
      {"zoom wide", {0xFF, 0x01, 0x00, 0x40, 0x00, 0x00, 0x41}, B(EncodeDrive(1, {.zoom = -1}))},
      {"focus far", {0xFF, 0x01, 0x00, 0x80, 0x00, 0x00, 0x81}, B(EncodeDrive(1, {.focus = 1}))},
      {"focus near", {0xFF, 0x01, 0x01, 0x00, 0x00, 0x00, 0x02}, B(EncodeDrive(1, {.focus = -1}))},
      {"iris open", {0xFF, 0x01, 0x02, 0x00, 0x00, 0x00, 0x03}, B(EncodeDrive(1, {.iris = 1}))},
      {"iris close", {0xFF, 0x01, 0x04, 0x00, 0x00, 0x00, 0x05}, B(EncodeDrive(1, {.iris = -1}))},
      {"camera on", {0xFF, 0x01, 0x88, 0x00, 0x00, 0x00, 0x89}, B(CameraOn(1))},
      {"camera off", {0xFF, 0x01, 0x08, 0x00, 0x00, 0x00, 0x09}, B(CameraOff(1))},
      {"addr 10 camera on + focus far + tilt down 0x20", {0xFF, 0x0A, 0x88, 0x90, 0x00, 0x20, 0x42},
       B(EncodeDrive(10, {.tilt = -1, .tilt_speed = 0x20, .focus = 1, .camera = 1}))},
      {"set preset 1", {0xFF, 0x01, 0x00, 0x03, 0x00, 0x01, 0x05}, B(SetPreset(1, 1))},
      {"clear preset 15 addr 12", {0xFF, 0x0C, 0x00, 0x05, 0x00, 0x0F, 0x20}, B(ClearPreset(12, 15))},
      {"go to preset 255 addr 255", {0xFF, 0xFF, 0x00, 0x07, 0x00, 0xFF, 0x05}, B(GoToPreset(255, 255))},
      {"go to zero pan (preset 0x22)", {0xFF, 0x01, 0x00, 0x07, 0x00, 0x22, 0x2A}, B(GoToPreset(1, 0x22))},
      {"zoom speed 1 addr 12", {0xFF, 0x0C, 0x00, 0x25, 0x00, 0x01, 0x32}, B(ZoomSpeed(12, 1))},
      {"focus speed 3 addr 12", {0xFF, 0x0C, 0x00, 0x27, 0x00, 0x03, 0x36}, B(FocusSpeed(12, 3))},
      {"write 'F' at column 32 addr 11", {0xFF, 0x0B, 0x00, 0x15, 0x20, 0x46, 0x86}, B(WriteChar(11, 32, 'F'))},
      {"set pan 90.00", {0xFF, 0x01, 0x00, 0x4B, 0x23, 0x28, 0x97}, B(SetPanCentideg(1, 9000))},
      {"set pan 123.45", {0xFF, 0x01, 0x00, 0x4B, 0x30, 0x39, 0xB5}, B(SetPanCentideg(1, 12345))},
      {"set pan 361.00 wrapped", {0xFF, 0x01, 0x00, 0x4B, 0x00, 0x64, 0xB0}, B(SetPanCentideg(1, 36100))},
      {"set pan 0", {0xFF, 0x01, 0x00, 0x4B, 0x00, 0x00, 0x4C}, B(SetPanCentideg(1, 0))},
      {"set pan word 36000 (raw)", {0xFF, 0x01, 0x00, 0x4B, 0x8C, 0xA0, 0x78}, B(Extended(1, Op::kSetPan, 0x8C, 0xA0))},
      {"set tilt 45.00", {0xFF, 0x01, 0x00, 0x4D, 0x11, 0x94, 0xF3}, B(SetTiltRaw(1, 4500))},
      {"set tilt 36000 (level)", {0xFF, 0x01, 0x00, 0x4D, 0x8C, 0xA0, 0x7A}, B(SetTiltRaw(1, 36000))},
      {"query pan", {0xFF, 0x01, 0x00, 0x51, 0x00, 0x00, 0x52}, B(QueryPan(1))},
      {"query tilt", {0xFF, 0x01, 0x00, 0x53, 0x00, 0x00, 0x54}, B(QueryTilt(1))},
      {"query zoom", {0xFF, 0x01, 0x00, 0x55, 0x00, 0x00, 0x56}, B(QueryZoom(1))},
      {"pan response 0.00", {0xFF, 0x01, 0x00, 0x59, 0x00, 0x00, 0x5A}, B(PositionResponse(1, Op::kPanResponse, 0))},
      {"pan response 180.00", {0xFF, 0x01, 0x00, 0x59, 0x46, 0x50, 0xF0}, B(PositionResponse(1, Op::kPanResponse, 18000))},
      {"tilt response 45.00 (checksum wraps)", {0xFF, 0x01, 0x00, 0x5B, 0x11, 0x94, 0x01},
       B(PositionResponse(1, Op::kTiltResponse, 4500))},
      {"query part number", {0xFF, 0x01, 0x00, 0x45, 0x00, 0x00, 0x46}, B(QueryPartNumber(1))},
  };
}

TEST(PelcoDCodecTest, EncodesEveryVectorOfTheProtocolsDoc) {
  for (const auto& v : Vectors()) EXPECT_EQ(v.encoded, v.expected) << v.legend;
}

TEST(PelcoDCodecTest, DecodesEveryVectorBackToTheSameFrame) {
  for (const auto& v : Vectors()) {
    auto f = DecodeFrame(v.expected);
    ASSERT_TRUE(f) << v.legend << ": " << f.error().ToString();
    EXPECT_EQ(B(*f), v.expected) << v.legend;
  }
}

TEST(PelcoDCodecTest, RejectsObsPtzModulo100Checksum) {
  // obs-ptz issue #132 trace: the diagonal move with sum % 100 = 0x2D; our encoder gives 0x91.
  Bytes buggy = {0xFF, 0x01, 0x00, 0x12, 0x3F, 0x3F, 0x2D};
  auto r = DecodeFrame(buggy);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  StreamDecoder d;
  d.Feed(buggy);
  EXPECT_FALSE(d.Next().has_value());
}

TEST(PelcoDCodecTest, GeneralReplyOfTheSpecExample) {
  // Go to zero pan FF 01 00 07 00 22 2A -> general reply FF 01 00 2A (§2.7).
  Frame cmd = *GoToPreset(1, 0x22);
  auto reply = GeneralReply(cmd, 0x00);
  EXPECT_EQ(Bytes(reply.begin(), reply.end()), (Bytes{0xFF, 0x01, 0x00, 0x2A}));
  auto alarm = DecodeGeneralReply(Bytes{0xFF, 0x01, 0x00, 0x2A}, cmd);
  ASSERT_TRUE(alarm);
  EXPECT_EQ(*alarm, 0);
  EXPECT_FALSE(DecodeGeneralReply(Bytes{0xFF, 0x01, 0x00, 0x2B}, cmd));
  EXPECT_FALSE(DecodeGeneralReply(Bytes{0xFF, 0x02, 0x00, 0x2A}, cmd));
  auto with_alarm = GeneralReply(cmd, 0x05);
  EXPECT_EQ(*DecodeGeneralReply(Bytes(with_alarm.begin(), with_alarm.end()), cmd), 0x05);
}

TEST(PelcoDCodecTest, PartNumberReplyOfTheSpecExample) {
  // FF 01 00 45 00 00 46 -> FF 01 "DD53CBW" zeros 13 (§2.7, pelcodrs' test of the manual p.22).
  Bytes expected = {0xFF, 0x01, 0x44, 0x44, 0x35, 0x33, 0x43, 0x42, 0x57, 0x00,
                    0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x13};
  Frame q = QueryPartNumber(1);
  auto enc = PartNumberReply(q, "DD53CBW");
  EXPECT_EQ(Bytes(enc.begin(), enc.end()), expected);
  auto dec = DecodePartNumberReply(expected, q);
  ASSERT_TRUE(dec) << dec.error().ToString();
  EXPECT_EQ(*dec, "DD53CBW");
  expected[17] ^= 1;
  EXPECT_FALSE(DecodePartNumberReply(expected, q));
}

TEST(PelcoDCodecTest, RoundTripsEveryExtendedOpcode) {
  const Op ops[] = {Op::kExtendedResponse, Op::kSetPreset, Op::kClearPreset, Op::kGoToPreset, Op::kSetAux,
                    Op::kClearAux, Op::kRemoteReset, Op::kSetZoneStart, Op::kSetZoneEnd, Op::kWriteChar,
                    Op::kClearScreen, Op::kAlarmAck, Op::kZoneScanOn, Op::kZoneScanOff, Op::kPatternStart,
                    Op::kPatternStop, Op::kPatternRun, Op::kZoomSpeed, Op::kFocusSpeed, Op::kResetCamera,
                    Op::kAutoFocus, Op::kAutoIris, Op::kAgc, Op::kBacklight, Op::kAutoWhiteBalance,
                    Op::kPhaseDelayMode, Op::kShutterSpeed, Op::kLineLockPhase, Op::kWhiteBalanceRb,
                    Op::kWhiteBalanceMg, Op::kGain, Op::kAutoIrisLevel, Op::kAutoIrisPeak, Op::kQuery,
                    Op::kPresetScan, Op::kSetZeroPosition, Op::kSetPan, Op::kSetTilt, Op::kSetZoom, Op::kQueryPan,
                    Op::kQueryTilt, Op::kQueryZoom, Op::kPanResponse, Op::kTiltResponse, Op::kZoomResponse,
                    Op::kSetMagnification, Op::kQueryMagnification, Op::kMagnificationResponse, Op::kEchoMode,
                    Op::kSetBaud, Op::kQueryDeviceType, Op::kDeviceTypeResponse, Op::kQueryDiagnostics,
                    Op::kDiagnosticsResponse, Op::kVersionInfo, Op::kEverest, Op::kTimeSet, Op::kScreenMove};
  for (Op op : ops) {
    EXPECT_EQ(static_cast<uint8_t>(op) & 1, 1) << "extended opcodes are odd: " << static_cast<int>(op);
    for (uint8_t d1 : {0x00, 0x7F, 0xFF})
      for (uint8_t d2 : {0x00, 0x80, 0xFF}) {
        Frame f = Extended(0x21, op, d1, d2, d1 == 0x7F ? 1 : 0);
        auto back = DecodeFrame(B(f));
        ASSERT_TRUE(back);
        EXPECT_EQ(*back, f);
      }
  }
}

TEST(PelcoDCodecTest, RoundTripsEveryStandardDriveCombination) {
  for (int pan = -1; pan <= 1; ++pan)
    for (int tilt = -1; tilt <= 1; ++tilt)
      for (int zoom = -1; zoom <= 1; ++zoom)
        for (int focus = -1; focus <= 1; ++focus)
          for (int iris = -1; iris <= 1; ++iris) {
            Drive d{.pan = pan, .tilt = tilt, .pan_speed = 0x3F, .tilt_speed = 0x01, .zoom = zoom, .focus = focus, .iris = iris};
            auto f = EncodeDrive(7, d);
            if (iris != 0 && focus < 0) {
              EXPECT_FALSE(f);  // iris and focus-near share command 1 in a way no receiver documents
              continue;
            }
            ASSERT_TRUE(f);
            EXPECT_FALSE(f->IsExtended());
            EXPECT_EQ((f->cmd2 & kCmd2PanRight) != 0, pan > 0);
            EXPECT_EQ((f->cmd2 & kCmd2PanLeft) != 0, pan < 0);
            EXPECT_EQ((f->cmd2 & kCmd2TiltUp) != 0, tilt > 0);
            EXPECT_EQ((f->cmd2 & kCmd2TiltDown) != 0, tilt < 0);
            EXPECT_EQ((f->cmd2 & kCmd2ZoomTele) != 0, zoom > 0);
            EXPECT_EQ((f->cmd2 & kCmd2ZoomWide) != 0, zoom < 0);
            EXPECT_EQ((f->cmd2 & kCmd2FocusFar) != 0, focus > 0);
            EXPECT_EQ((f->cmd1 & kCmd1FocusNear) != 0, focus < 0);
            EXPECT_EQ((f->cmd1 & kCmd1IrisOpen) != 0, iris > 0);
            EXPECT_EQ((f->cmd1 & kCmd1IrisClose) != 0, iris < 0);
            EXPECT_EQ(f->data1, pan ? 0x3F : 0);
            EXPECT_EQ(f->data2, tilt ? 0x01 : 0);
            auto back = DecodeFrame(B(*f));
            ASSERT_TRUE(back);
            EXPECT_EQ(*back, *f);
          }
  EXPECT_EQ(B(AutoScan(1)), (Bytes{0xFF, 0x01, 0x90, 0x00, 0x00, 0x00, 0x91}));
  EXPECT_EQ(B(ManualScan(1)), (Bytes{0xFF, 0x01, 0x10, 0x00, 0x00, 0x00, 0x11}));
}

TEST(PelcoDCodecTest, RefusesInvalidArguments) {
  EXPECT_FALSE(EncodeDrive(1, {.pan = 1, .pan_speed = 0x40}));            // turbo not enabled
  EXPECT_TRUE(EncodeDrive(1, {.pan = 1, .pan_speed = 0x40}, uint8_t{0x40}));  // enabled per device
  EXPECT_FALSE(EncodeDrive(1, {.tilt = 1, .tilt_speed = 0x40}, uint8_t{0x40}));  // turbo is pan only
  EXPECT_FALSE(EncodeDrive(1, {.pan = 2}));
  EXPECT_FALSE(SetPreset(1, 0));
  EXPECT_FALSE(GoToPreset(1, 256));
  EXPECT_FALSE(ZoomSpeed(1, 4));
  EXPECT_FALSE(FocusSpeed(1, -1));
  EXPECT_FALSE(WriteChar(1, 40, 'A'));
  EXPECT_FALSE(WriteChar(1, 0, '\n'));
  EXPECT_FALSE(SetAux(1, 0));
  EXPECT_FALSE(SetBaud(1, 57600));
  EXPECT_EQ(B(SetBaud(1, 115200)), (Bytes{0xFF, 0x01, 0x00, 0x67, 0x00, 0x05, 0x6D}));
  EXPECT_EQ(B(SetPanCentideg(1, -100)), B(SetPanCentideg(1, 35900)));  // negative wraps
}

TEST(PelcoDCodecTest, DecodeFrameRejectsWrongLengthSyncAndChecksum) {
  EXPECT_FALSE(DecodeFrame(Bytes{0xFF, 0x01, 0x00, 0x00, 0x00, 0x01}));
  EXPECT_FALSE(DecodeFrame(Bytes{0xFE, 0x01, 0x00, 0x00, 0x00, 0x00, 0x01}));
  EXPECT_FALSE(DecodeFrame(Bytes{0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x02}));
}

TEST(PelcoDCodecTest, StreamFindsFramesAfterGarbageContainingSync) {
  // Garbage with 0xFF that does not checksum, then a frame whose data contains 0xFF.
  Bytes frame = {0xFF, 0xFF, 0x00, 0x07, 0x00, 0xFF, 0x05};
  Bytes stream = {0x12, 0xFF, 0x01, 0x02, 0xFF, 0x33};
  stream.insert(stream.end(), frame.begin(), frame.end());
  StreamDecoder d;
  d.Feed(stream);
  auto f = d.Next();
  ASSERT_TRUE(f);
  EXPECT_EQ(B(f->frame), frame);
  EXPECT_EQ(f->offset, 6u);
  EXPECT_FALSE(d.Next());
}

TEST(PelcoDCodecTest, StreamByteAtATimeMatchesWholeBuffer) {
  std::vector<Bytes> frames = {B(Stop(1)), B(QueryPan(3)), B(PositionResponse(1, Op::kPanResponse, 18000)),
                               B(*GoToPreset(255, 255))};
  StreamDecoder d;
  std::vector<Bytes> got;
  for (const auto& f : frames)
    for (uint8_t b : f) {
      d.Feed(std::span<const uint8_t>(&b, 1));
      while (auto s = d.Next()) got.push_back(B(s->frame));
    }
  EXPECT_EQ(got, frames);
}

TEST(PelcoDCodecTest, DropPartialPreventsTheLostChecksumTrap) {
  // §2.9: a reply whose checksum byte was lost leaves 6 bytes; the next reply's FF would complete
  // it. Find the stale 6 bytes for which that fabricated frame would be checksum-valid.
  Bytes next = B(PositionResponse(1, Op::kPanResponse, 0x1234));
  Bytes stale;
  for (int v = 0; v < 256 && stale.empty(); ++v) {
    Bytes cand = {0xFF, 0x01, 0x00, 0x59, 0x00, static_cast<uint8_t>(v)};
    Bytes joined = cand;
    joined.push_back(0xFF);
    if (DecodeFrame(joined)) stale = cand;
  }
  ASSERT_FALSE(stale.empty());
  {
    StreamDecoder d;
    d.Feed(stale);
    d.Feed(next);
    auto f = d.Next();
    ASSERT_TRUE(f);
    EXPECT_NE(B(f->frame), next) << "without the idle-gap flush the stale frame wins";
  }
  StreamDecoder d;
  d.Feed(stale);
  d.DropPartial();  // the driver does this after an idle gap
  d.Feed(next);
  auto f = d.Next();
  ASSERT_TRUE(f);
  EXPECT_EQ(B(f->frame), next);
}

}  // namespace
}  // namespace ptzcal::drivers::pelco_d
