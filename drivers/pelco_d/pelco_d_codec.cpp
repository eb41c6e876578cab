#include "drivers/pelco_d/pelco_d_codec.h"

#include <algorithm>

namespace ptzcal::drivers::pelco_d {
namespace {

Error Garbled(std::string why) { return Error{Errc::kGarbledReply, 0, std::move(why)}; }

bool ValidDir(int d) { return d >= -1 && d <= 1; }

Result<Frame> PresetFrame(uint8_t address, Op op, int preset) {
  if (preset < 1 || preset > 255)
    return MakeError(Errc::kInvalidArgument, "Pelco-D preset " + std::to_string(preset) + " outside 1..255");
  return Extended(address, op, 0, static_cast<uint8_t>(preset));
}

}  // namespace

uint8_t Checksum(std::span<const uint8_t> bytes) {
  unsigned sum = 0;
  for (uint8_t b : bytes) sum += b;
  return static_cast<uint8_t>(sum & 0xFF);
}

Result<Frame> EncodeDrive(uint8_t address, const Drive& d, std::optional<uint8_t> turbo_code) {
  if (!ValidDir(d.pan) || !ValidDir(d.tilt) || !ValidDir(d.zoom) || !ValidDir(d.focus) || !ValidDir(d.iris) ||
      !ValidDir(d.camera) || !ValidDir(d.scan))
    return MakeError(Errc::kInvalidArgument, "Pelco-D drive directions must be -1, 0 or +1");
  bool turbo = turbo_code && d.pan_speed == *turbo_code;
  if (d.pan_speed > kMaxSpeed && !turbo)
    return MakeError(Errc::kInvalidArgument, "Pelco-D pan speed " + std::to_string(d.pan_speed) + " above 0x3F");
  if (d.tilt_speed > kMaxSpeed)
    return MakeError(Errc::kInvalidArgument, "Pelco-D tilt speed " + std::to_string(d.tilt_speed) + " above 0x3F");
  if (d.iris != 0 && d.focus < 0)
    return MakeError(Errc::kInvalidArgument, "Pelco-D cannot combine iris with focus near in one frame");
  Frame f;
  f.address = address;
  if (d.camera > 0) f.cmd1 |= kCmd1Sense | kCmd1CameraOnOff;
  if (d.camera < 0) f.cmd1 |= kCmd1CameraOnOff;
  if (d.scan != 0 && d.camera != 0) return MakeError(Errc::kInvalidArgument, "Pelco-D: camera on/off and scan share the Sense bit");
  if (d.scan > 0) f.cmd1 |= kCmd1Sense | kCmd1AutoScan;
  if (d.scan < 0) f.cmd1 |= kCmd1AutoScan;
  if (d.iris > 0) f.cmd1 |= kCmd1IrisOpen;
  if (d.iris < 0) f.cmd1 |= kCmd1IrisClose;
  if (d.focus < 0) f.cmd1 |= kCmd1FocusNear;
  if (d.focus > 0) f.cmd2 |= kCmd2FocusFar;
  if (d.zoom > 0) f.cmd2 |= kCmd2ZoomTele;
  if (d.zoom < 0) f.cmd2 |= kCmd2ZoomWide;
  if (d.tilt > 0) f.cmd2 |= kCmd2TiltUp;
  if (d.tilt < 0) f.cmd2 |= kCmd2TiltDown;
  if (d.pan > 0) f.cmd2 |= kCmd2PanRight;
  if (d.pan < 0) f.cmd2 |= kCmd2PanLeft;
  f.data1 = d.pan != 0 ? d.pan_speed : 0;
  f.data2 = d.tilt != 0 ? d.tilt_speed : 0;
  return f;
}

Frame Stop(uint8_t address) { return Frame{address, 0, 0, 0, 0}; }
Frame CameraOn(uint8_t address) { return Frame{address, kCmd1Sense | kCmd1CameraOnOff, 0, 0, 0}; }
Frame CameraOff(uint8_t address) { return Frame{address, kCmd1CameraOnOff, 0, 0, 0}; }
Frame AutoScan(uint8_t address) { return Frame{address, kCmd1Sense | kCmd1AutoScan, 0, 0, 0}; }
Frame ManualScan(uint8_t address) { return Frame{address, kCmd1AutoScan, 0, 0, 0}; }

Frame Extended(uint8_t address, Op op, uint8_t data1, uint8_t data2, uint8_t cmd1) {
  return Frame{address, cmd1, static_cast<uint8_t>(op), data1, data2};
}

Result<Frame> SetPreset(uint8_t address, int preset) { return PresetFrame(address, Op::kSetPreset, preset); }
Result<Frame> ClearPreset(uint8_t address, int preset) { return PresetFrame(address, Op::kClearPreset, preset); }
Result<Frame> GoToPreset(uint8_t address, int preset) { return PresetFrame(address, Op::kGoToPreset, preset); }

Result<Frame> SetAux(uint8_t address, int aux) {
  if (aux < 1 || aux > 8) return MakeError(Errc::kInvalidArgument, "Pelco-D auxiliary must be 1..8");
  return Extended(address, Op::kSetAux, 0, static_cast<uint8_t>(aux));
}
Result<Frame> ClearAux(uint8_t address, int aux) {
  if (aux < 1 || aux > 8) return MakeError(Errc::kInvalidArgument, "Pelco-D auxiliary must be 1..8");
  return Extended(address, Op::kClearAux, 0, static_cast<uint8_t>(aux));
}

Result<Frame> ZoomSpeed(uint8_t address, int speed) {
  if (speed < 0 || speed > 3) return MakeError(Errc::kInvalidArgument, "Pelco-D zoom speed must be 0..3");
  return Extended(address, Op::kZoomSpeed, 0, static_cast<uint8_t>(speed));
}
Result<Frame> FocusSpeed(uint8_t address, int speed) {
  if (speed < 0 || speed > 3) return MakeError(Errc::kInvalidArgument, "Pelco-D focus speed must be 0..3");
  return Extended(address, Op::kFocusSpeed, 0, static_cast<uint8_t>(speed));
}

Result<Frame> WriteChar(uint8_t address, int column, char c) {
  if (column < 0 || column > 39) return MakeError(Errc::kInvalidArgument, "Pelco-D OSD column must be 0..39");
  if (c < 0x20 || c > 0x7E) return MakeError(Errc::kInvalidArgument, "Pelco-D OSD character must be printable ASCII");
  return Extended(address, Op::kWriteChar, static_cast<uint8_t>(column), static_cast<uint8_t>(c));
}

Result<Frame> SetBaud(uint8_t address, int baud) {
  static constexpr int kBauds[] = {2400, 4800, 9600, 19200, 38400, 115200};
  for (uint8_t i = 0; i < 6; ++i)
    if (kBauds[i] == baud) return Extended(address, Op::kSetBaud, 0, i);
  return MakeError(Errc::kInvalidArgument, "Pelco-D cannot set baud " + std::to_string(baud));
}

Frame SetPanCentideg(uint8_t address, long centideg) {
  long v = centideg % 36000;
  if (v < 0) v += 36000;
  return Extended(address, Op::kSetPan, static_cast<uint8_t>(v >> 8), static_cast<uint8_t>(v & 0xFF));
}
Frame SetTiltRaw(uint8_t address, uint16_t raw) {
  return Extended(address, Op::kSetTilt, static_cast<uint8_t>(raw >> 8), static_cast<uint8_t>(raw & 0xFF));
}
Frame SetZoomRaw(uint8_t address, uint16_t raw) {
  return Extended(address, Op::kSetZoom, static_cast<uint8_t>(raw >> 8), static_cast<uint8_t>(raw & 0xFF));
}
Frame QueryPan(uint8_t address) { return Extended(address, Op::kQueryPan); }
Frame QueryTilt(uint8_t address) { return Extended(address, Op::kQueryTilt); }
Frame QueryZoom(uint8_t address) { return Extended(address, Op::kQueryZoom); }
Frame QueryPartNumber(uint8_t address) { return Extended(address, Op::kQuery); }
Frame PositionResponse(uint8_t address, Op response_op, uint16_t value) {
  return Extended(address, response_op, static_cast<uint8_t>(value >> 8), static_cast<uint8_t>(value & 0xFF));
}

std::array<uint8_t, 4> GeneralReply(const Frame& answered, uint8_t alarm) {
  return {kSync, answered.address, alarm, static_cast<uint8_t>(answered.Checksum() + alarm)};
}

std::array<uint8_t, 18> PartNumberReply(const Frame& answered, const std::string& part_number) {
  std::array<uint8_t, 18> r{};
  r[0] = kSync;
  r[1] = answered.address;
  for (size_t i = 0; i < 15; ++i) r[2 + i] = i < part_number.size() ? static_cast<uint8_t>(part_number[i]) : 0;
  unsigned sum = answered.Checksum();
  for (size_t i = 1; i < 17; ++i) sum += r[i];
  r[17] = static_cast<uint8_t>(sum & 0xFF);
  return r;
}

Result<Frame> DecodeFrame(std::span<const uint8_t> b) {
  if (b.size() != kFrameSize) return std::unexpected(Garbled("Pelco-D frame of " + std::to_string(b.size()) + " bytes, not 7"));
  if (b[0] != kSync) return std::unexpected(Garbled("Pelco-D frame does not start with 0xFF"));
  if (Checksum(b.subspan(1, 5)) != b[6]) return std::unexpected(Garbled("Pelco-D checksum mismatch"));
  return Frame{b[1], b[2], b[3], b[4], b[5]};
}

Result<uint8_t> DecodeGeneralReply(std::span<const uint8_t> b, const Frame& answered) {
  if (b.size() != 4) return std::unexpected(Garbled("Pelco-D general reply of " + std::to_string(b.size()) + " bytes, not 4"));
  if (b[0] != kSync) return std::unexpected(Garbled("Pelco-D general reply does not start with 0xFF"));
  if (b[1] != answered.address) return std::unexpected(Garbled("Pelco-D general reply from another address"));
  if (static_cast<uint8_t>(answered.Checksum() + b[2]) != b[3])
    return std::unexpected(Garbled("Pelco-D general reply checksum mismatch"));
  return b[2];
}

Result<std::string> DecodePartNumberReply(std::span<const uint8_t> b, const Frame& answered) {
  if (b.size() != 18) return std::unexpected(Garbled("Pelco-D query reply of " + std::to_string(b.size()) + " bytes, not 18"));
  if (b[0] != kSync || b[1] != answered.address) return std::unexpected(Garbled("Pelco-D query reply header wrong"));
  unsigned sum = answered.Checksum();
  for (size_t i = 1; i < 17; ++i) sum += b[i];
  if (static_cast<uint8_t>(sum & 0xFF) != b[17]) return std::unexpected(Garbled("Pelco-D query reply checksum mismatch"));
  std::string s;
  for (size_t i = 2; i < 17 && b[i] != 0; ++i) {
    if (b[i] < 0x20 || b[i] > 0x7E) return std::unexpected(Garbled("Pelco-D part number is not ASCII"));
    s += static_cast<char>(b[i]);
  }
  return s;
}

void StreamDecoder::Feed(std::span<const uint8_t> bytes) {
  // Compact now and then so the buffer stays small on an endless stream.
  if (pos_ > 4096 && pos_ * 2 > buf_.size()) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<long>(pos_));
    base_offset_ += pos_;
    pos_ = 0;
  }
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
}

std::optional<StreamFrame> StreamDecoder::Next() {
  for (;;) {
    // Skip to the next sync byte.
    size_t start = pos_;
    while (pos_ < buf_.size() && buf_[pos_] != kSync) ++pos_;
    discarded_ += pos_ - start;
    if (buf_.size() - pos_ < kFrameSize) return std::nullopt;
    std::span<const uint8_t> cand(buf_.data() + pos_, kFrameSize);
    if (Checksum(cand.subspan(1, 5)) == cand[6]) {
      StreamFrame out{Frame{cand[1], cand[2], cand[3], cand[4], cand[5]}, base_offset_ + pos_};
      pos_ += kFrameSize;
      return out;
    }
    // Not a frame: this 0xFF was data or garbage. Drop it alone and search on.
    ++pos_;
    ++discarded_;
  }
}

void StreamDecoder::DropPartial() {
  discarded_ += buf_.size() - pos_;
  base_offset_ += buf_.size();
  buf_.clear();
  pos_ = 0;
}

}  // namespace ptzcal::drivers::pelco_d
