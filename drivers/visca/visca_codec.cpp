#include "drivers/visca/visca_codec.h"

#include <string>

namespace ptzcal::drivers::visca {
namespace {

Error Garbled(std::string why) { return Error{Errc::kGarbledReply, 0, std::move(why)}; }

Result<uint8_t> Header(int address) {
  if (address < 1 || address > 7)
    return MakeError(Errc::kInvalidArgument, "VISCA camera address " + std::to_string(address) + " outside 1..7");
  return static_cast<uint8_t>(0x80 | address);
}

Result<Packet> Simple(int address, std::initializer_list<uint8_t> body) {
  auto h = Header(address);
  if (!h) return std::unexpected(h.error());
  Packet p{*h};
  p.insert(p.end(), body);
  p.push_back(kTerminator);
  return p;
}

Result<void> CheckSpeeds(uint8_t pan_speed, uint8_t tilt_speed) {
  if (pan_speed == 0 || tilt_speed == 0)
    return MakeError(Errc::kInvalidArgument, "VISCA speed 0 is invalid (cameras answer syntax error)");
  if (pan_speed > 0x18 || tilt_speed > 0x18)
    return MakeError(Errc::kInvalidArgument, "VISCA pan/tilt speed above 0x18");
  return {};
}

bool FitsSigned(int32_t v, int nibbles) {
  int64_t lim = int64_t{1} << (4 * nibbles - 1);
  return v >= -lim && v < lim;
}

Result<Packet> PanTiltPositioned(uint8_t op, int address, uint8_t pan_speed, uint8_t tilt_speed, int32_t pan,
                                 int32_t tilt, const Layout& layout) {
  auto h = Header(address);
  if (!h) return std::unexpected(h.error());
  if (auto s = CheckSpeeds(pan_speed, tilt_speed); !s) return std::unexpected(s.error());
  if ((layout.pan_nibbles != 4 && layout.pan_nibbles != 5) || (layout.tilt_nibbles != 4 && layout.tilt_nibbles != 5))
    return MakeError(Errc::kInvalidArgument, "VISCA position widths are 4 or 5 nibbles");
  if (!FitsSigned(pan, layout.pan_nibbles) || !FitsSigned(tilt, layout.tilt_nibbles))
    return MakeError(Errc::kInvalidArgument, "VISCA position does not fit the model's nibble width");
  Packet p{*h, 0x01, 0x06, op, pan_speed, layout.single_speed ? uint8_t{0} : tilt_speed};
  AppendNibbles(p, pan, layout.pan_nibbles);
  AppendNibbles(p, tilt, layout.tilt_nibbles);
  p.push_back(kTerminator);
  return p;
}

Result<Packet> VariableSpeed(int address, uint8_t category, uint8_t op, uint8_t fixed, uint8_t variable_base,
                             std::optional<int> speed) {
  if (!speed) return Simple(address, {0x01, category, op, fixed});
  if (*speed < 0 || *speed > 7) return MakeError(Errc::kInvalidArgument, "VISCA zoom/focus speed outside 0..7");
  return Simple(address, {0x01, category, op, static_cast<uint8_t>(variable_base | *speed)});
}

Result<Packet> Direct(int address, uint8_t op, uint16_t position) {
  auto h = Header(address);
  if (!h) return std::unexpected(h.error());
  Packet p{*h, 0x01, 0x04, op};
  AppendNibbles(p, position, 4);
  p.push_back(kTerminator);
  return p;
}

Result<Packet> Memory(int address, uint8_t action, int preset) {
  if (preset < 0 || preset > 15) return MakeError(Errc::kInvalidArgument, "VISCA memory preset outside 0..15");
  return Simple(address, {0x01, 0x04, 0x3F, action, static_cast<uint8_t>(preset)});
}

}  // namespace

void AppendNibbles(Packet& out, int32_t value, int nibbles) {
  uint32_t v = static_cast<uint32_t>(value);
  for (int i = nibbles - 1; i >= 0; --i) out.push_back(static_cast<uint8_t>((v >> (4 * i)) & 0x0F));
}

int32_t DecodeNibbles(std::span<const uint8_t> bytes, bool is_signed) {
  uint32_t v = 0;
  for (uint8_t b : bytes) v = (v << 4) | (b & 0x0F);
  int bits = static_cast<int>(bytes.size()) * 4;
  if (is_signed && bits > 0 && bits < 32 && (v & (uint32_t{1} << (bits - 1)))) {
    return static_cast<int32_t>(static_cast<int64_t>(v) - (int64_t{1} << bits));
  }
  return static_cast<int32_t>(v);
}

Packet AddressSet() { return {0x88, 0x30, 0x01, kTerminator}; }
Packet IfClearBroadcast() { return {0x88, 0x01, 0x00, 0x01, kTerminator}; }
Result<Packet> IfClear(int address) { return Simple(address, {0x01, 0x00, 0x01}); }
Result<Packet> Cancel(int address, int socket) {
  if (socket < 1 || socket > 2) return MakeError(Errc::kInvalidArgument, "VISCA socket must be 1 or 2");
  return Simple(address, {static_cast<uint8_t>(0x20 | socket)});
}
Result<Packet> PowerOn(int address) { return Simple(address, {0x01, 0x04, 0x00, 0x02}); }
Result<Packet> PowerOff(int address) { return Simple(address, {0x01, 0x04, 0x00, 0x03}); }

Result<Packet> PanTiltDrive(int address, uint8_t pan_speed, uint8_t tilt_speed, PanDir pan, TiltDir tilt) {
  if (auto s = CheckSpeeds(pan_speed, tilt_speed); !s) return std::unexpected(s.error());
  return Simple(address, {0x01, 0x06, 0x01, pan_speed, tilt_speed, static_cast<uint8_t>(pan), static_cast<uint8_t>(tilt)});
}
Result<Packet> PanTiltStop(int address, uint8_t pan_speed, uint8_t tilt_speed) {
  return PanTiltDrive(address, pan_speed, tilt_speed, PanDir::kStop, TiltDir::kStop);
}
Result<Packet> PanTiltAbsolute(int address, uint8_t pan_speed, uint8_t tilt_speed, int32_t pan, int32_t tilt,
                               const Layout& layout) {
  return PanTiltPositioned(0x02, address, pan_speed, tilt_speed, pan, tilt, layout);
}
Result<Packet> PanTiltRelative(int address, uint8_t pan_speed, uint8_t tilt_speed, int32_t pan, int32_t tilt,
                               const Layout& layout) {
  return PanTiltPositioned(0x03, address, pan_speed, tilt_speed, pan, tilt, layout);
}
Result<Packet> PanTiltHome(int address) { return Simple(address, {0x01, 0x06, 0x04}); }
Result<Packet> PanTiltReset(int address) { return Simple(address, {0x01, 0x06, 0x05}); }
Result<Packet> PanTiltLimitSet(int address, bool up_right, int32_t pan, int32_t tilt) {
  auto h = Header(address);
  if (!h) return std::unexpected(h.error());
  if (!FitsSigned(pan, 4) || !FitsSigned(tilt, 4)) return MakeError(Errc::kInvalidArgument, "VISCA limit outside 16 bits");
  Packet p{*h, 0x01, 0x06, 0x07, 0x00, static_cast<uint8_t>(up_right ? 1 : 0)};
  AppendNibbles(p, pan, 4);
  AppendNibbles(p, tilt, 4);
  p.push_back(kTerminator);
  return p;
}
Result<Packet> PanTiltLimitClear(int address, bool up_right) {
  return Simple(address, {0x01, 0x06, 0x07, 0x01, static_cast<uint8_t>(up_right ? 1 : 0), 0x07, 0x0F, 0x0F, 0x0F,
                          0x07, 0x0F, 0x0F, 0x0F});
}

Result<Packet> ZoomStop(int address) { return Simple(address, {0x01, 0x04, 0x07, 0x00}); }
Result<Packet> ZoomTele(int address, std::optional<int> speed) { return VariableSpeed(address, 0x04, 0x07, 0x02, 0x20, speed); }
Result<Packet> ZoomWide(int address, std::optional<int> speed) { return VariableSpeed(address, 0x04, 0x07, 0x03, 0x30, speed); }
Result<Packet> ZoomDirect(int address, uint16_t position) { return Direct(address, 0x47, position); }
Result<Packet> FocusStop(int address) { return Simple(address, {0x01, 0x04, 0x08, 0x00}); }
Result<Packet> FocusFar(int address, std::optional<int> speed) { return VariableSpeed(address, 0x04, 0x08, 0x02, 0x20, speed); }
Result<Packet> FocusNear(int address, std::optional<int> speed) { return VariableSpeed(address, 0x04, 0x08, 0x03, 0x30, speed); }
Result<Packet> FocusDirect(int address, uint16_t position) { return Direct(address, 0x48, position); }
Result<Packet> FocusAuto(int address, bool on) { return Simple(address, {0x01, 0x04, 0x38, static_cast<uint8_t>(on ? 0x02 : 0x03)}); }
Result<Packet> FocusOnePush(int address) { return Simple(address, {0x01, 0x04, 0x18, 0x01}); }
Result<Packet> MemoryReset(int address, int preset) { return Memory(address, 0x00, preset); }
Result<Packet> MemorySet(int address, int preset) { return Memory(address, 0x01, preset); }
Result<Packet> MemoryRecall(int address, int preset) { return Memory(address, 0x02, preset); }

Result<Packet> VersionInquiry(int address) { return Simple(address, {0x09, 0x00, 0x02}); }
Result<Packet> ZoomPositionInquiry(int address) { return Simple(address, {0x09, 0x04, 0x47}); }
Result<Packet> PanTiltPositionInquiry(int address) { return Simple(address, {0x09, 0x06, 0x12}); }
Result<Packet> PanTiltMaxSpeedInquiry(int address) { return Simple(address, {0x09, 0x06, 0x11}); }
Result<Packet> PanTiltStatusInquiry(int address) { return Simple(address, {0x09, 0x06, 0x10}); }
Result<Packet> FocusModeInquiry(int address) { return Simple(address, {0x09, 0x04, 0x38}); }
Result<Packet> PowerInquiry(int address) { return Simple(address, {0x09, 0x04, 0x00}); }

bool IsInquiry(std::span<const uint8_t> packet) { return packet.size() >= 3 && packet[1] == 0x09; }

const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kMessageLength: return "message length error";
    case ErrorCode::kSyntax: return "syntax error";
    case ErrorCode::kBufferFull: return "command buffer full";
    case ErrorCode::kCancelled: return "command cancelled";
    case ErrorCode::kNoSocket: return "no socket";
    case ErrorCode::kNotExecutable: return "command not executable";
  }
  return "unknown VISCA error";
}

Result<Reply> ParseReply(std::span<const uint8_t> p) {
  if (p.size() < 3 || p.size() > kMaxPacket) return std::unexpected(Garbled("VISCA reply of " + std::to_string(p.size()) + " bytes"));
  if (p.back() != kTerminator) return std::unexpected(Garbled("VISCA reply not terminated by FF"));
  for (size_t i = 1; i + 1 < p.size(); ++i)
    if (p[i] == kTerminator) return std::unexpected(Garbled("VISCA reply with FF inside"));
  Reply r;
  uint8_t h = p[0];
  if (h == 0x88) {
    if (p.size() == 4 && p[1] == 0x30 && p[2] >= 0x01 && p[2] <= 0x08) {
      r.kind = ReplyKind::kAddressSet;
      r.next_address = p[2];
      return r;
    }
    if (p.size() == 5 && p[1] == 0x01 && p[2] == 0x00 && p[3] == 0x01) {
      r.kind = ReplyKind::kIfClearBroadcast;
      return r;
    }
    return std::unexpected(Garbled("VISCA broadcast that is no reply"));
  }
  if ((h & 0x80) == 0 || (h & 0x0F) != 0 || h < 0x90)
    return std::unexpected(Garbled("VISCA reply header must be 90..F0"));
  r.sender = (h >> 4) - 8;
  uint8_t t = p[1];
  int y = t & 0x0F;
  if (p.size() == 3 && t == 0x38) {
    r.kind = ReplyKind::kNetworkChange;
    return r;
  }
  switch (t & 0xF0) {
    case 0x40:
      if (p.size() != 3 || y < 1 || y > 2) return std::unexpected(Garbled("VISCA ACK malformed"));
      r.kind = ReplyKind::kAck;
      r.socket = y;
      return r;
    case 0x50:
      if (y > 2) return std::unexpected(Garbled("VISCA completion names socket > 2"));
      if (p.size() > 3 && y != 0) return std::unexpected(Garbled("VISCA completion with data from a command socket"));
      r.kind = ReplyKind::kCompletion;
      r.socket = y;
      r.data.assign(p.begin() + 2, p.end() - 1);
      return r;
    case 0x60: {
      if (p.size() != 4 || y > 2) return std::unexpected(Garbled("VISCA error reply malformed"));
      uint8_t e = p[2];
      if (e != 0x01 && e != 0x02 && e != 0x03 && e != 0x04 && e != 0x05 && e != 0x41)
        return std::unexpected(Garbled("VISCA error code unknown"));
      r.kind = ReplyKind::kError;
      r.socket = y;
      r.error = static_cast<ErrorCode>(e);
      return r;
    }
    default:
      return std::unexpected(Garbled("VISCA reply type unknown"));
  }
}

Packet EncodeAck(int sender, int socket) {
  return {static_cast<uint8_t>((sender + 8) << 4), static_cast<uint8_t>(0x40 | socket), kTerminator};
}
Packet EncodeCompletion(int sender, int socket, std::span<const uint8_t> data) {
  Packet p;
  p.reserve(data.size() + 3);
  p.push_back(static_cast<uint8_t>((sender + 8) << 4));
  p.push_back(static_cast<uint8_t>(0x50 | socket));
  for (uint8_t b : data) p.push_back(b);
  p.push_back(kTerminator);
  return p;
}
Packet EncodeError(int sender, int socket, ErrorCode code) {
  return {static_cast<uint8_t>((sender + 8) << 4), static_cast<uint8_t>(0x60 | socket), static_cast<uint8_t>(code),
          kTerminator};
}
Packet EncodeNetworkChange(int sender) { return {static_cast<uint8_t>((sender + 8) << 4), 0x38, kTerminator}; }

Result<PanTiltPosition> DecodePanTiltPosition(const Reply& r) {
  if (r.kind != ReplyKind::kCompletion || r.socket != 0) return std::unexpected(Garbled("not an inquiry reply"));
  int pan_n = 0;
  if (r.data.size() == 8) pan_n = 4;
  else if (r.data.size() == 9) pan_n = 5;
  else return std::unexpected(Garbled("pan-tilt position reply with " + std::to_string(r.data.size()) + " data bytes"));
  for (uint8_t b : r.data)
    if (b > 0x0F) return std::unexpected(Garbled("pan-tilt position reply byte above 0F"));
  std::span<const uint8_t> d(r.data);
  return PanTiltPosition{DecodeNibbles(d.subspan(0, pan_n), true), DecodeNibbles(d.subspan(pan_n, 4), true)};
}

Packet EncodePanTiltPosition(int sender, int32_t pan, int32_t tilt, const Layout& layout) {
  Packet data;
  AppendNibbles(data, pan, layout.pan_nibbles);
  AppendNibbles(data, tilt, layout.tilt_nibbles);
  return EncodeCompletion(sender, 0, data);
}

Result<uint16_t> DecodeZoomPosition(const Reply& r) {
  if (r.kind != ReplyKind::kCompletion || r.socket != 0 || r.data.size() != 4)
    return std::unexpected(Garbled("zoom position reply needs 4 data bytes"));
  for (uint8_t b : r.data)
    if (b > 0x0F) return std::unexpected(Garbled("zoom position reply byte above 0F"));
  return static_cast<uint16_t>(DecodeNibbles(r.data, false));
}

Result<PanTiltMaxSpeed> DecodePanTiltMaxSpeed(const Reply& r) {
  if (r.kind != ReplyKind::kCompletion || r.socket != 0 || r.data.size() != 2 || r.data[0] == 0 || r.data[1] == 0)
    return std::unexpected(Garbled("max speed reply needs two non-zero bytes"));
  return PanTiltMaxSpeed{r.data[0], r.data[1]};
}

Result<Version> DecodeVersion(const Reply& r) {
  if (r.kind != ReplyKind::kCompletion || r.socket != 0 || r.data.size() != 7)
    return std::unexpected(Garbled("version reply needs 7 data bytes"));
  const auto& d = r.data;
  return Version{static_cast<uint16_t>(d[0] << 8 | d[1]), static_cast<uint16_t>(d[2] << 8 | d[3]),
                 static_cast<uint16_t>(d[4] << 8 | d[5]), d[6]};
}

void Framer::Feed(std::span<const uint8_t> bytes) {
  if (pos_ > 4096 && pos_ * 2 > buf_.size()) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<long>(pos_));
    base_offset_ += pos_;
    pos_ = 0;
  }
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
}

std::optional<StreamPacket> Framer::Next() {
  for (;;) {
    size_t start = pos_;
    while (pos_ < buf_.size() && (buf_[pos_] < 0x80 || buf_[pos_] == kTerminator)) ++pos_;
    discarded_ += pos_ - start;
    if (pos_ >= buf_.size()) return std::nullopt;
    // buf_[pos_] is a header byte; find the end.
    size_t i = pos_ + 1;
    bool restarted = false;
    for (; i < buf_.size(); ++i) {
      uint8_t b = buf_[i];
      if (b == kTerminator) break;
      if (b >= 0x80 || i - pos_ + 1 >= kMaxPacket) {
        // A new header, or too long to be a packet: what came before was not one.
        size_t skip = b >= 0x80 ? i : i;
        discarded_ += skip - pos_;
        pos_ = skip;
        restarted = true;
        break;
      }
    }
    if (restarted) continue;
    if (i >= buf_.size()) return std::nullopt;  // incomplete
    size_t len = i - pos_ + 1;
    if (len < 3) {
      discarded_ += len;
      pos_ = i + 1;
      continue;
    }
    StreamPacket out{Packet(buf_.begin() + static_cast<long>(pos_), buf_.begin() + static_cast<long>(i + 1)), base_offset_ + pos_};
    pos_ = i + 1;
    return out;
  }
}

void Framer::Reset() {
  discarded_ += buf_.size() - pos_;
  base_offset_ += buf_.size();
  buf_.clear();
  pos_ = 0;
}

Result<std::vector<uint8_t>> EncodeIp(const IpPacket& p) {
  if (p.payload.empty() || p.payload.size() > kMaxPacket)
    return MakeError(Errc::kInvalidArgument, "VISCA over IP payload must be 1..16 bytes");
  std::vector<uint8_t> d;
  uint16_t t = static_cast<uint16_t>(p.type);
  uint16_t n = static_cast<uint16_t>(p.payload.size());
  d = {static_cast<uint8_t>(t >> 8), static_cast<uint8_t>(t), static_cast<uint8_t>(n >> 8), static_cast<uint8_t>(n),
       static_cast<uint8_t>(p.sequence >> 24), static_cast<uint8_t>(p.sequence >> 16),
       static_cast<uint8_t>(p.sequence >> 8), static_cast<uint8_t>(p.sequence)};
  d.insert(d.end(), p.payload.begin(), p.payload.end());
  return d;
}

Result<IpPacket> DecodeIp(std::span<const uint8_t> d) {
  if (d.size() < 9) return std::unexpected(Garbled("VISCA over IP datagram shorter than 9 bytes"));
  uint16_t t = static_cast<uint16_t>(d[0] << 8 | d[1]);
  uint16_t n = static_cast<uint16_t>(d[2] << 8 | d[3]);
  switch (static_cast<IpType>(t)) {
    case IpType::kCommand: case IpType::kInquiry: case IpType::kReply: case IpType::kDeviceSetting:
    case IpType::kControl: case IpType::kControlReply: break;
    default: return std::unexpected(Garbled("VISCA over IP payload type unknown"));
  }
  if (n < 1 || n > kMaxPacket || n != d.size() - 8)
    return std::unexpected(Garbled("VISCA over IP length field disagrees with the datagram"));
  IpPacket p;
  p.type = static_cast<IpType>(t);
  p.sequence = static_cast<uint32_t>(d[4]) << 24 | static_cast<uint32_t>(d[5]) << 16 | static_cast<uint32_t>(d[6]) << 8 | d[7];
  p.payload.assign(d.begin() + 8, d.end());
  return p;
}

IpPacket IpReset(uint32_t sequence) { return IpPacket{IpType::kControl, sequence, {0x01}}; }

}  // namespace ptzcal::drivers::visca
