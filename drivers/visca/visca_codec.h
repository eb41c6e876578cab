// VISCA codec: pure bytes <-> messages, no I/O, no time. Encoders for address set, IF_Clear
// (broadcast and per camera), cancel, pan-tilt drive/absolute/relative/home/reset/limits, zoom
// stop/tele/wide/variable/direct, focus stop/far/near/variable/direct/auto, memory presets, power,
// and the inquiries (version, zoom, pan-tilt position with 4- or 5-nibble pan, max speed, status,
// focus mode, power); a reply parser (ACK and completion by socket, every error reply, address-set
// reply, network change, the broadcast IF_Clear echo); a stream framer; and the 8-byte VISCA over
// IP header (Sony UDP 52381).
//
// Implements docs/hardware-protocols.md §3.1-3.9. Speeds are never zero in anything this
// codec encodes (BRC-300 rejects a zero speed even in the stop packet, §3.7), and the broadcast
// IF_Clear is 88 01 00 01 FF (not obs-ptz's transposed 88 01 00 10 FF, §3.2).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "drivers/common/driver_error.h"

namespace ptzcal::drivers::visca {

inline constexpr uint8_t kTerminator = 0xFF;
inline constexpr size_t kMaxPacket = 16;
// FCB camera blocks answer "message length error" above 14 bytes [21], but the standard absolute
// move is 15 bytes and 16 with a 5-nibble pan (BRC-H700): the general bound is kMaxPacket.

using Packet = std::vector<uint8_t>;

enum class PanDir : uint8_t { kLeft = 1, kRight = 2, kStop = 3 };
enum class TiltDir : uint8_t { kUp = 1, kDown = 2, kStop = 3 };

// How a model lays out positions: 4 nibbles (16-bit two's complement) or 5 (20-bit, BRC-300,
// BRC-H700); some models take one speed for both axes in absolute/relative moves (SRG-X400).
struct Layout {
  int pan_nibbles = 4;
  int tilt_nibbles = 4;
  bool single_speed = false;
};

// Address 1..7 for every per-camera packet.
Packet AddressSet();          // 88 30 01 FF
Packet IfClearBroadcast();    // 88 01 00 01 FF
Result<Packet> IfClear(int address);
Result<Packet> Cancel(int address, int socket);  // socket 1..2
Result<Packet> PowerOn(int address);
Result<Packet> PowerOff(int address);

// Speeds: pan 1..max_pan, tilt 1..max_tilt (the model's maxima, usually 0x18/0x14); zero refused.
Result<Packet> PanTiltDrive(int address, uint8_t pan_speed, uint8_t tilt_speed, PanDir pan, TiltDir tilt);
Result<Packet> PanTiltStop(int address, uint8_t pan_speed, uint8_t tilt_speed);
Result<Packet> PanTiltAbsolute(int address, uint8_t pan_speed, uint8_t tilt_speed, int32_t pan, int32_t tilt,
                               const Layout& layout = {});
Result<Packet> PanTiltRelative(int address, uint8_t pan_speed, uint8_t tilt_speed, int32_t pan, int32_t tilt,
                               const Layout& layout = {});
Result<Packet> PanTiltHome(int address);
Result<Packet> PanTiltReset(int address);
// corner: true = up-right, false = down-left.
Result<Packet> PanTiltLimitSet(int address, bool up_right, int32_t pan, int32_t tilt);
Result<Packet> PanTiltLimitClear(int address, bool up_right);

Result<Packet> ZoomStop(int address);
Result<Packet> ZoomTele(int address, std::optional<int> speed = std::nullopt);  // speed 0..7
Result<Packet> ZoomWide(int address, std::optional<int> speed = std::nullopt);
Result<Packet> ZoomDirect(int address, uint16_t position);
Result<Packet> FocusStop(int address);
Result<Packet> FocusFar(int address, std::optional<int> speed = std::nullopt);
Result<Packet> FocusNear(int address, std::optional<int> speed = std::nullopt);
Result<Packet> FocusDirect(int address, uint16_t position);
Result<Packet> FocusAuto(int address, bool on);
Result<Packet> FocusOnePush(int address);
Result<Packet> MemoryReset(int address, int preset);   // preset 0..15
Result<Packet> MemorySet(int address, int preset);
Result<Packet> MemoryRecall(int address, int preset);

Result<Packet> VersionInquiry(int address);
Result<Packet> ZoomPositionInquiry(int address);
Result<Packet> PanTiltPositionInquiry(int address);
Result<Packet> PanTiltMaxSpeedInquiry(int address);
Result<Packet> PanTiltStatusInquiry(int address);
Result<Packet> FocusModeInquiry(int address);
Result<Packet> PowerInquiry(int address);

bool IsInquiry(std::span<const uint8_t> packet);  // second byte 09

// Nibble encoding of a signed value in n nibbles (two's complement), §3.4.
void AppendNibbles(Packet& out, int32_t value, int nibbles);
int32_t DecodeNibbles(std::span<const uint8_t> bytes, bool is_signed);  // bytes.size() nibbles

enum class ErrorCode : uint8_t {
  kMessageLength = 0x01,
  kSyntax = 0x02,
  kBufferFull = 0x03,
  kCancelled = 0x04,
  kNoSocket = 0x05,
  kNotExecutable = 0x41,
};
const char* ToString(ErrorCode code);

enum class ReplyKind {
  kAck,               // z0 4y FF
  kCompletion,        // z0 5y [data] FF (data only for inquiries, socket 0)
  kError,             // z0 6y ee FF
  kAddressSet,        // 88 30 0w FF
  kIfClearBroadcast,  // 88 01 00 01 FF coming back round the daisy chain
  kNetworkChange,     // z0 38 FF
};

struct Reply {
  ReplyKind kind = ReplyKind::kAck;
  int sender = 0;  // camera address 1..7 (header high nibble - 8); 0 for broadcasts
  int socket = 0;
  ErrorCode error = ErrorCode::kSyntax;  // for kError
  int next_address = 0;                  // for kAddressSet: w
  std::vector<uint8_t> data;             // inquiry data between 50 and FF
  bool operator==(const Reply&) const = default;
};

// Parses one complete packet (header .. FF). kGarbledReply when it is not a reply this codec knows.
Result<Reply> ParseReply(std::span<const uint8_t> packet);

// Encoders of replies (the simulated camera sends these; tests round-trip them).
Packet EncodeAck(int sender, int socket);
Packet EncodeCompletion(int sender, int socket, std::span<const uint8_t> data = {});
Packet EncodeError(int sender, int socket, ErrorCode code);
Packet EncodeNetworkChange(int sender);

struct PanTiltPosition {
  int32_t pan = 0;  // raw counts, sign-extended from the reply's width
  int32_t tilt = 0;
};
// By length: 8 data nibbles = 4+4, 9 = 5+4 (BRC-300); anything else is garbled.
Result<PanTiltPosition> DecodePanTiltPosition(const Reply& reply);
Packet EncodePanTiltPosition(int sender, int32_t pan, int32_t tilt, const Layout& layout = {});
Result<uint16_t> DecodeZoomPosition(const Reply& reply);
struct PanTiltMaxSpeed {
  uint8_t pan = 0;
  uint8_t tilt = 0;
};
Result<PanTiltMaxSpeed> DecodePanTiltMaxSpeed(const Reply& reply);
struct Version {
  uint16_t vendor = 0;  // 0x0020 Sony
  uint16_t model = 0;
  uint16_t rom = 0;
  uint8_t sockets = 0;
};
Result<Version> DecodeVersion(const Reply& reply);

// A packet found in a byte stream, with the stream offset of its header byte.
struct StreamPacket {
  Packet bytes;
  uint64_t offset = 0;
};

// Splits a serial byte stream into packets: a packet starts at a header byte (0x80..0xFE) and
// ends at the first FF; a second header byte before the FF restarts the packet there (the first
// was garbage or truncated), and a packet longer than 16 bytes is dropped. Protocol bytes inside
// packets are below 0x80 (nibble-encoded values, speeds, categories), which is what makes the
// restart rule safe.
class Framer {
 public:
  void Feed(std::span<const uint8_t> bytes);
  std::optional<StreamPacket> Next();
  void Reset();
  uint64_t discarded() const { return discarded_; }

 private:
  std::vector<uint8_t> buf_;
  size_t pos_ = 0;
  uint64_t base_offset_ = 0;
  uint64_t discarded_ = 0;
};

// VISCA over IP (Sony, UDP 52381): 8-byte header + payload.
enum class IpType : uint16_t {
  kCommand = 0x0100,
  kInquiry = 0x0110,
  kReply = 0x0111,
  kDeviceSetting = 0x0120,
  kControl = 0x0200,
  kControlReply = 0x0201,
};
inline constexpr uint16_t kDefaultIpPort = 52381;

struct IpPacket {
  IpType type = IpType::kCommand;
  uint32_t sequence = 0;
  std::vector<uint8_t> payload;
  bool operator==(const IpPacket&) const = default;
};
Result<std::vector<uint8_t>> EncodeIp(const IpPacket& packet);
Result<IpPacket> DecodeIp(std::span<const uint8_t> datagram);
// The control RESET (payload 01) that zeroes the camera's sequence counter.
IpPacket IpReset(uint32_t sequence = 0);

}  // namespace ptzcal::drivers::visca
