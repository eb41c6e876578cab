// Pelco-D codec: pure bytes <-> messages, no I/O, no time. Encoders for every standard command
// (pan/tilt/zoom/focus/iris bits, camera on/off, scans) and the extended set (presets, aux, zones,
// patterns, lens speeds, OSD, adjustments, the absolute pan/tilt/zoom set and queries), decoders
// for the 7-byte frames (commands and extended replies), the 4-byte general reply and the 18-byte
// part-number reply, and a stream decoder that resynchronises on 0xFF but accepts only
// checksum-valid frames (0xFF also occurs inside frames).
//
// Implements docs/hardware-protocols.md §2.1-2.9 (frame, command bits, extended table,
// presets, absolute positioning, replies, resynchronisation). The checksum is the sum of bytes
// 2..6 modulo 256 (not modulo 100, obs-ptz's bug in §2.10).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers::pelco_d {

inline constexpr uint8_t kSync = 0xFF;
inline constexpr size_t kFrameSize = 7;

// Command 1 bits.
inline constexpr uint8_t kCmd1Sense = 0x80;
inline constexpr uint8_t kCmd1AutoScan = 0x10;
inline constexpr uint8_t kCmd1CameraOnOff = 0x08;
inline constexpr uint8_t kCmd1IrisClose = 0x04;
inline constexpr uint8_t kCmd1IrisOpen = 0x02;
inline constexpr uint8_t kCmd1FocusNear = 0x01;
// Command 2 bits (bit 0 set marks an extended command).
inline constexpr uint8_t kCmd2FocusFar = 0x80;
inline constexpr uint8_t kCmd2ZoomWide = 0x40;
inline constexpr uint8_t kCmd2ZoomTele = 0x20;
inline constexpr uint8_t kCmd2TiltDown = 0x10;
inline constexpr uint8_t kCmd2TiltUp = 0x08;
inline constexpr uint8_t kCmd2PanLeft = 0x04;
inline constexpr uint8_t kCmd2PanRight = 0x02;

inline constexpr uint8_t kMaxSpeed = 0x3F;

// Extended opcodes (command 2), the table of §2.4.
enum class Op : uint8_t {
  kExtendedResponse = 0x01,
  kSetPreset = 0x03,
  kClearPreset = 0x05,
  kGoToPreset = 0x07,
  kSetAux = 0x09,
  kClearAux = 0x0B,
  kRemoteReset = 0x0F,
  kSetZoneStart = 0x11,
  kSetZoneEnd = 0x13,
  kWriteChar = 0x15,
  kClearScreen = 0x17,
  kAlarmAck = 0x19,
  kZoneScanOn = 0x1B,
  kZoneScanOff = 0x1D,
  kPatternStart = 0x1F,
  kPatternStop = 0x21,
  kPatternRun = 0x23,
  kZoomSpeed = 0x25,
  kFocusSpeed = 0x27,
  kResetCamera = 0x29,
  kAutoFocus = 0x2B,
  kAutoIris = 0x2D,
  kAgc = 0x2F,
  kBacklight = 0x31,
  kAutoWhiteBalance = 0x33,
  kPhaseDelayMode = 0x35,
  kShutterSpeed = 0x37,
  kLineLockPhase = 0x39,
  kWhiteBalanceRb = 0x3B,
  kWhiteBalanceMg = 0x3D,
  kGain = 0x3F,
  kAutoIrisLevel = 0x41,
  kAutoIrisPeak = 0x43,
  kQuery = 0x45,
  kPresetScan = 0x47,
  kSetZeroPosition = 0x49,
  kSetPan = 0x4B,
  kSetTilt = 0x4D,
  kSetZoom = 0x4F,
  kQueryPan = 0x51,
  kQueryTilt = 0x53,
  kQueryZoom = 0x55,
  kPanResponse = 0x59,
  kTiltResponse = 0x5B,
  kZoomResponse = 0x5D,
  kSetMagnification = 0x5F,
  kQueryMagnification = 0x61,
  kMagnificationResponse = 0x63,
  kEchoMode = 0x65,
  kSetBaud = 0x67,
  kQueryDeviceType = 0x6B,
  kDeviceTypeResponse = 0x6D,
  kQueryDiagnostics = 0x6F,
  kDiagnosticsResponse = 0x71,
  kVersionInfo = 0x73,
  kEverest = 0x75,
  kTimeSet = 0x77,
  kScreenMove = 0x79,
};

struct Frame {
  uint8_t address = 1;
  uint8_t cmd1 = 0;
  uint8_t cmd2 = 0;
  uint8_t data1 = 0;
  uint8_t data2 = 0;

  uint8_t Checksum() const { return static_cast<uint8_t>(address + cmd1 + cmd2 + data1 + data2); }
  std::array<uint8_t, kFrameSize> Bytes() const { return {kSync, address, cmd1, cmd2, data1, data2, Checksum()}; }
  bool IsExtended() const { return (cmd2 & 1) != 0; }
  uint16_t Word() const { return static_cast<uint16_t>((data1 << 8) | data2); }
  bool operator==(const Frame&) const = default;
};

uint8_t Checksum(std::span<const uint8_t> bytes_2_to_6);

// Standard (non-extended) commands. Directions: +1 right/up/tele/far/open, -1 the other way, 0 none.
struct Drive {
  int pan = 0;
  int tilt = 0;
  uint8_t pan_speed = 0;   // 0..0x3F, or the device's turbo code (0x40 or 0xFF) when pan is full speed
  uint8_t tilt_speed = 0;  // 0..0x3F
  int zoom = 0;
  int focus = 0;
  int iris = 0;
  int camera = 0;  // +1 camera on (Sense|on-off), -1 camera off, 0 unchanged
  int scan = 0;    // +1 auto scan (Sense|scan), -1 manual scan, 0 unchanged
};
// Fails on speeds above 0x3F (except a turbo_code the caller allows), on directions outside -1..1.
Result<Frame> EncodeDrive(uint8_t address, const Drive& drive, std::optional<uint8_t> turbo_code = std::nullopt);
Frame Stop(uint8_t address);
Frame CameraOn(uint8_t address);
Frame CameraOff(uint8_t address);
Frame AutoScan(uint8_t address);
Frame ManualScan(uint8_t address);

// Extended commands.
Frame Extended(uint8_t address, Op op, uint8_t data1 = 0, uint8_t data2 = 0, uint8_t cmd1 = 0);
// Presets 1..255 (0 is invalid everywhere); the per-device whitelist is checked by the driver.
Result<Frame> SetPreset(uint8_t address, int preset);
Result<Frame> ClearPreset(uint8_t address, int preset);
Result<Frame> GoToPreset(uint8_t address, int preset);
Result<Frame> SetAux(uint8_t address, int aux);    // 1..8
Result<Frame> ClearAux(uint8_t address, int aux);  // 1..8
Result<Frame> ZoomSpeed(uint8_t address, int speed);   // 0..3
Result<Frame> FocusSpeed(uint8_t address, int speed);  // 0..3
Result<Frame> WriteChar(uint8_t address, int column, char c);  // column 0..39, printable ASCII
Result<Frame> SetBaud(uint8_t address, int baud);  // 2400, 4800, 9600, 19200, 38400, 115200
// The absolute set (§2.6). SetPan takes hundredths of a degree and wraps to [0, 36000); tilt and
// zoom take the device's raw word (the tilt convention is per model, see the driver).
Frame SetPanCentideg(uint8_t address, long centideg);
Frame SetTiltRaw(uint8_t address, uint16_t raw);
Frame SetZoomRaw(uint8_t address, uint16_t raw);
Frame QueryPan(uint8_t address);
Frame QueryTilt(uint8_t address);
Frame QueryZoom(uint8_t address);
Frame QueryPartNumber(uint8_t address);
// Extended position responses (the simulated dome sends these; drivers decode them).
Frame PositionResponse(uint8_t address, Op response_op, uint16_t value);

// The general reply (4 bytes: FF, address, alarm, (command checksum + alarm)).
std::array<uint8_t, 4> GeneralReply(const Frame& answered, uint8_t alarm);
// The 18-byte part-number reply to kQuery: 15 ASCII bytes, checksum (sum of bytes 2..17 + command
// checksum).
std::array<uint8_t, 18> PartNumberReply(const Frame& answered, const std::string& part_number);

// Decoders of one complete buffer. Errors are kGarbledReply with the reason.
Result<Frame> DecodeFrame(std::span<const uint8_t> bytes);
Result<uint8_t> DecodeGeneralReply(std::span<const uint8_t> bytes, const Frame& answered);  // -> alarm byte
Result<std::string> DecodePartNumberReply(std::span<const uint8_t> bytes, const Frame& answered);

// A decoded frame with its position in the byte stream (for logs and the fuzz test).
struct StreamFrame {
  Frame frame;
  uint64_t offset = 0;  // stream offset of the 0xFF that starts it
};

// Stream decoder for 7-byte frames: finds a 0xFF with six bytes after it whose checksum is right;
// on a bad checksum it drops only that 0xFF and searches again, so a frame hidden behind garbage
// that contains 0xFF is still found. DropPartial() forgets an incomplete frame (call it after an
// idle gap on the line: §2.9's lost-checksum trap, where the next frame's 0xFF would complete a
// stale frame into a fabricated valid one).
class StreamDecoder {
 public:
  void Feed(std::span<const uint8_t> bytes);
  std::optional<StreamFrame> Next();
  void DropPartial();
  size_t pending() const { return buf_.size() - pos_; }
  uint64_t discarded() const { return discarded_; }  // bytes skipped while resynchronising

 private:
  std::vector<uint8_t> buf_;
  size_t pos_ = 0;
  uint64_t base_offset_ = 0;  // stream offset of buf_[0]
  uint64_t discarded_ = 0;
};

}  // namespace ptzcal::drivers::pelco_d
