#include "drivers/can/canopen.h"

#include <algorithm>
#include <cstdio>
#include <utility>

namespace ptzcal::drivers {
namespace {

constexpr uint32_t kFunctionMask = 0x780;
constexpr uint32_t kEmcyBase = 0x080;
constexpr uint32_t kSdoTxBase = 0x580;  // server -> client
constexpr uint32_t kSdoRxBase = 0x600;  // client -> server
constexpr uint32_t kHeartbeatBase = 0x700;

std::string Hex(uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%0*X", digits, v);
  return buf;
}

bool ValidNode(uint8_t node) { return node >= 1 && node <= 127; }

}  // namespace

std::optional<EmcyMessage> DecodeEmcy(const can_frame& frame) {
  const uint32_t id = frame.can_id & CAN_SFF_MASK;
  if ((id & kFunctionMask) != kEmcyBase || (id & 0x7F) == 0 || frame.len < 3) return std::nullopt;
  EmcyMessage m;
  m.node = static_cast<uint8_t>(id & 0x7F);
  m.code = static_cast<uint16_t>(frame.data[0] | (frame.data[1] << 8));
  m.error_register = frame.data[2];
  for (int i = 0; i < 5 && 3 + i < frame.len; ++i) m.data[i] = frame.data[3 + i];
  return m;
}

std::string DescribeEmcyCode(uint16_t code) {
  if (code == 0x0000) return "error reset / no error";
  if (code == kEmcyHeartbeatError) return "heartbeat / life guard error";
  switch (code >> 12) {
    case 0x1: return "generic error";
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x5: return "device hardware";
    case 0x6: return "device software";
    case 0x7: return "additional modules";
    case 0x8: return "monitoring";
    case 0x9: return "external error";
    case 0xF: return (code >> 8) == 0xFF ? "device specific" : "additional functions";
    default: return "unknown error class";
  }
}

std::string DescribeSdoAbort(uint32_t code) {
  switch (code) {
    case 0x05030000: return "toggle bit not alternated";
    case 0x05040000: return "SDO protocol timed out";
    case 0x05040001: return "command specifier not valid or unknown";
    case 0x05040005: return "out of memory";
    case 0x06010000: return "unsupported access to an object";
    case 0x06010001: return "attempt to read a write-only object";
    case 0x06010002: return "attempt to write a read-only object";
    case 0x06020000: return "object does not exist";
    case 0x06040041: return "object cannot be mapped to the PDO";
    case 0x06040042: return "PDO length exceeded";
    case 0x06040043: return "general parameter incompatibility";
    case 0x06040047: return "general internal incompatibility";
    case 0x06060000: return "access failed due to a hardware error";
    case 0x06070010: return "data type does not match, length does not match";
    case 0x06070012: return "data type does not match, length too high";
    case 0x06070013: return "data type does not match, length too low";
    case 0x06090011: return "sub-index does not exist";
    case 0x06090030: return "value range of parameter exceeded";
    case 0x06090031: return "value of parameter written too high";
    case 0x06090032: return "value of parameter written too low";
    case 0x06090036: return "maximum value is less than minimum value";
    case 0x060A0023: return "resource not available";
    case 0x08000000: return "general error";
    case 0x08000020: return "data cannot be transferred or stored";
    case 0x08000021: return "data cannot be transferred or stored because of local control";
    case 0x08000022: return "data cannot be transferred or stored because of the present device state";
    case 0x08000023: return "object dictionary not present";
    case 0x08000024: return "no data available";
    default: return "unknown abort code";
  }
}

CanOpenMaster::CanOpenMaster(CanPort* port) : port_(port) {}

std::string CanOpenMaster::ObjectName(uint8_t node, uint16_t index, uint8_t subindex) const {
  return "node " + std::to_string(node) + " object " + Hex(index, 4) + ":" + Hex(subindex, 2).substr(2);
}

void CanOpenMaster::Dispatch(const can_frame& frame) {
  const uint32_t id = frame.can_id & CAN_SFF_MASK;
  const uint32_t function = id & kFunctionMask;
  const uint8_t node = static_cast<uint8_t>(id & 0x7F);
  if (node == 0) return;
  if (function == kHeartbeatBase && frame.len >= 1) {
    NodeState& n = nodes_[node];
    n.state = static_cast<NmtState>(frame.data[0] & 0x7F);
    if (n.state == NmtState::kBootUp) n.boot_up = true;
    n.last_heartbeat = port_->clock().Now();
  } else if (function == kEmcyBase) {
    if (auto m = DecodeEmcy(frame)) {
      nodes_[node].last_emcy = *m;
      emcy_.push_back(*m);
      if (emcy_.size() > 64) emcy_.pop_front();
    }
  } else if (function == kSdoTxBase) {
    nodes_[node].sdo_reply = frame;
  }
}

Result<void> CanOpenMaster::Pump(int timeout_ms) {
  const auto deadline = port_->clock().After(timeout_ms);
  // Bounded even if the bus never falls silent.
  for (int i = 0; i < 10000; ++i) {
    const int64_t left = port_->clock().MsUntil(deadline);
    auto f = port_->Receive(static_cast<int>(std::max<int64_t>(0, left)));
    if (!f) {
      if (f.error().code == Errc::kTimeout) return {};
      return std::unexpected(f.error());
    }
    Dispatch(*f);
  }
  return {};
}

Result<void> CanOpenMaster::SendNmt(NmtCommand command, uint8_t node, int timeout_ms) {
  if (node > 127) return MakeError(Errc::kInvalidArgument, "NMT node " + std::to_string(node) + " is outside 0..127");
  return port_->Send(MakeFrame(0x000, {static_cast<uint8_t>(command), node}), timeout_ms);
}

Result<can_frame> CanOpenMaster::Transact(uint8_t node, const can_frame& request, uint16_t index, uint8_t subindex,
                                          int timeout_ms, const char* what) {
  if (!ValidNode(node)) return MakeError(Errc::kInvalidArgument, "SDO node " + std::to_string(node) + " is outside 1..127");
  if (timeout_ms <= 0) return MakeError(Errc::kInvalidArgument, "SDO timeout must be positive");
  NodeState& n = nodes_[node];
  // Drain and drop stale replies: the answer must come after this request.
  if (auto r = Pump(0); !r) return std::unexpected(r.error());
  n.sdo_reply.reset();
  const auto deadline = port_->clock().After(timeout_ms);
  if (auto r = port_->Send(request, timeout_ms); !r) return std::unexpected(r.error());
  for (;;) {
    if (n.sdo_reply) {
      const can_frame reply = *n.sdo_reply;
      n.sdo_reply.reset();
      const uint16_t ri = static_cast<uint16_t>(reply.data[1] | (reply.data[2] << 8));
      const uint8_t rs = reply.data[3];
      if (reply.len >= 4 && ri == index && rs == subindex) {
        if (reply.data[0] == 0x80) {
          const uint32_t code = reply.len >= 8 ? static_cast<uint32_t>(reply.data[4] | (reply.data[5] << 8) |
                                                                       (reply.data[6] << 16) |
                                                                       (static_cast<uint32_t>(reply.data[7]) << 24))
                                               : 0;
          n.last_abort = code;
          return MakeError(Errc::kDeviceError, "SDO " + std::string(what) + " of " + ObjectName(node, index, subindex) +
                                                   " aborted: " + Hex(code, 8) + " (" + DescribeSdoAbort(code) + ")");
        }
        return reply;
      }
      // A reply to something else (a late answer to an earlier request): keep waiting.
    }
    const int64_t left = port_->clock().MsUntil(deadline);
    if (left <= 0) break;
    auto f = port_->Receive(static_cast<int>(left));
    if (!f) {
      if (f.error().code == Errc::kTimeout) break;
      return std::unexpected(f.error());
    }
    Dispatch(*f);
  }
  // Give up, and tell the server so that it resets its transfer state.
  const uint32_t code = kSdoAbortTimeout;
  (void)port_->Send(MakeFrame(kSdoRxBase + node, {0x80, static_cast<uint8_t>(index & 0xFF), static_cast<uint8_t>(index >> 8),
                                                  subindex, static_cast<uint8_t>(code & 0xFF),
                                                  static_cast<uint8_t>((code >> 8) & 0xFF),
                                                  static_cast<uint8_t>((code >> 16) & 0xFF),
                                                  static_cast<uint8_t>(code >> 24)}),
                    20);
  std::string why = "no SDO reply to the " + std::string(what) + " of " + ObjectName(node, index, subindex) + " within " +
                    std::to_string(timeout_ms) + " ms (abort " + Hex(code, 8) + " sent)";
  if (auto hb = CheckHeartbeat(node); !hb) return MakeError(Errc::kDeviceGone, why + "; " + hb.error().message);
  return MakeError(Errc::kTimeout, why);
}

Result<void> CanOpenMaster::SdoDownload(uint8_t node, uint16_t index, uint8_t subindex, uint32_t value, int size,
                                        int timeout_ms) {
  if (size < 1 || size > 4) return MakeError(Errc::kInvalidArgument, "expedited SDO carries 1..4 bytes");
  // 0x20 | (4 - size) << 2 | expedited | size indicated: 0x2F, 0x2B, 0x27, 0x23.
  const uint8_t cs = static_cast<uint8_t>(0x23 | ((4 - size) << 2));
  const can_frame req = MakeFrame(kSdoRxBase + node, {cs, static_cast<uint8_t>(index & 0xFF), static_cast<uint8_t>(index >> 8),
                                                      subindex, static_cast<uint8_t>(value & 0xFF),
                                                      static_cast<uint8_t>(size > 1 ? (value >> 8) & 0xFF : 0),
                                                      static_cast<uint8_t>(size > 2 ? (value >> 16) & 0xFF : 0),
                                                      static_cast<uint8_t>(size > 3 ? value >> 24 : 0)});
  auto reply = Transact(node, req, index, subindex, timeout_ms, "download");
  if (!reply) return std::unexpected(reply.error());
  if (reply->data[0] != 0x60)
    return MakeError(Errc::kGarbledReply, "SDO download of " + ObjectName(node, index, subindex) +
                                              " answered with command " + Hex(reply->data[0], 2));
  return {};
}

Result<uint32_t> CanOpenMaster::SdoUpload(uint8_t node, uint16_t index, uint8_t subindex, int timeout_ms) {
  const can_frame req = MakeFrame(kSdoRxBase + node, {0x40, static_cast<uint8_t>(index & 0xFF), static_cast<uint8_t>(index >> 8),
                                                      subindex, 0, 0, 0, 0});
  auto reply = Transact(node, req, index, subindex, timeout_ms, "upload");
  if (!reply) return std::unexpected(reply.error());
  const uint8_t cs = reply->data[0];
  if ((cs & 0xE0) != 0x40)
    return MakeError(Errc::kGarbledReply, "SDO upload of " + ObjectName(node, index, subindex) +
                                              " answered with command " + Hex(cs, 2));
  if ((cs & 0x02) == 0) {
    // Segmented transfer: not needed for the objects a drive is run with. Abort it properly
    // (0x05040001, command specifier not supported).
    (void)port_->Send(MakeFrame(kSdoRxBase + node, {0x80, static_cast<uint8_t>(index & 0xFF), static_cast<uint8_t>(index >> 8),
                                                    subindex, 0x01, 0x00, 0x04, 0x05}),
                      20);
    return MakeError(Errc::kNotSupported, ObjectName(node, index, subindex) + " needs a segmented SDO upload");
  }
  // Size indicated: 4 - n bytes carried; otherwise take what the frame holds (devices often send
  // replies shorter than 8 bytes, canopen issue #5).
  int n = (cs & 0x01) != 0 ? 4 - ((cs >> 2) & 0x03) : 4;
  n = std::min(n, std::max(0, reply->len - 4));
  if (n <= 0) return MakeError(Errc::kGarbledReply, "SDO upload of " + ObjectName(node, index, subindex) + " carried no data");
  uint32_t v = 0;
  for (int i = 0; i < n; ++i) v |= static_cast<uint32_t>(reply->data[4 + i]) << (8 * i);
  return v;
}

void CanOpenMaster::WatchHeartbeat(uint8_t node, int limit_ms) {
  NodeState& n = nodes_[node];
  n.watch_since = port_->clock().Now();
  n.limit_ms = limit_ms;
}

void CanOpenMaster::UnwatchHeartbeat(uint8_t node) {
  auto it = nodes_.find(node);
  if (it != nodes_.end()) it->second.watch_since.reset();
}

Result<void> CanOpenMaster::CheckHeartbeat(uint8_t node) const {
  auto it = nodes_.find(node);
  if (it == nodes_.end() || !it->second.watch_since) return {};
  const NodeState& n = it->second;
  const auto since = n.last_heartbeat && *n.last_heartbeat > *n.watch_since ? *n.last_heartbeat : *n.watch_since;
  const auto silent = std::chrono::duration_cast<std::chrono::milliseconds>(port_->clock().Now() - since).count();
  if (silent > n.limit_ms)
    return MakeError(Errc::kDeviceGone, "node " + std::to_string(node) + " heartbeat lost (EMCY " +
                                            Hex(kEmcyHeartbeatError, 4) + "): none for " + std::to_string(silent) +
                                            " ms, limit " + std::to_string(n.limit_ms) + " ms");
  return {};
}

NmtState CanOpenMaster::State(uint8_t node) const {
  auto it = nodes_.find(node);
  return it == nodes_.end() ? NmtState::kUnknown : it->second.state;
}

bool CanOpenMaster::BootUpSeen(uint8_t node) const {
  auto it = nodes_.find(node);
  return it != nodes_.end() && it->second.boot_up;
}

Result<void> CanOpenMaster::WaitForBootUp(uint8_t node, int timeout_ms) {
  const auto deadline = port_->clock().After(timeout_ms);
  for (;;) {
    if (BootUpSeen(node)) return {};
    const int64_t left = port_->clock().MsUntil(deadline);
    if (left <= 0) return MakeError(Errc::kTimeout, "no boot-up from node " + std::to_string(node) + " within " +
                                                        std::to_string(timeout_ms) + " ms");
    auto f = port_->Receive(static_cast<int>(left));
    if (!f) {
      if (f.error().code == Errc::kTimeout) continue;
      return std::unexpected(f.error());
    }
    Dispatch(*f);
  }
}

std::optional<uint32_t> CanOpenMaster::LastAbortCode(uint8_t node) const {
  auto it = nodes_.find(node);
  return it == nodes_.end() ? std::nullopt : it->second.last_abort;
}

std::optional<EmcyMessage> CanOpenMaster::LastEmcy(uint8_t node) const {
  auto it = nodes_.find(node);
  return it == nodes_.end() ? std::nullopt : it->second.last_emcy;
}

std::deque<EmcyMessage> CanOpenMaster::TakeEmcy() { return std::exchange(emcy_, {}); }

}  // namespace ptzcal::drivers
