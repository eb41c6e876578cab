// CANopen master services on a CanPort (hardware-protocols.md sections 4.2-4.5, CiA 301): NMT
// commands, an SDO client for expedited transfers (<= 4 bytes) with abort codes, per-request
// timeouts and an abort sent when giving up, a heartbeat consumer that reports a node gone when
// it stops beating, and EMCY decoding. One SDO transaction per node at a time; every frame read
// while waiting is dispatched, so heartbeats and EMCY are never lost to an SDO wait.
#pragma once

#include <linux/can.h>

#include <array>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>

#include "drivers/can/can_port.h"
#include "drivers/common/driver_error.h"

namespace ptzcal::drivers {

enum class NmtCommand : uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

enum class NmtState : uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
  kUnknown = 0xFF,  // nothing heard yet
};

// The EMCY code of a heartbeat (life guard) error, CiA 301; what a lost heartbeat is reported as.
inline constexpr uint16_t kEmcyHeartbeatError = 0x8130;
// The abort code the client sends when it gives up waiting (SDO protocol timed out).
inline constexpr uint32_t kSdoAbortTimeout = 0x05040000;

struct EmcyMessage {
  uint8_t node = 0;
  uint16_t code = 0;
  uint8_t error_register = 0;
  std::array<uint8_t, 5> data{};
};

// nullopt unless the frame is an EMCY (0x080 + node, node 1..127) of at least 3 bytes.
std::optional<EmcyMessage> DecodeEmcy(const can_frame& frame);
// "current" for 0x2xxx, "error reset / no error" for 0x0000, ...
std::string DescribeEmcyCode(uint16_t code);
// The text of an SDO abort code (CiA 301 table, as canopen's sdo/exceptions.py lists it).
std::string DescribeSdoAbort(uint32_t code);

class CanOpenMaster {
 public:
  // `port` is borrowed and must stay open while this object is used.
  explicit CanOpenMaster(CanPort* port);

  Result<void> SendNmt(NmtCommand command, uint8_t node, int timeout_ms = 100);

  // Expedited download of `size` (1..4) bytes of `value`, little-endian. kDeviceError on an abort
  // (LastAbortCode() has the code), kTimeout when the node does not answer in time (an abort
  // 0x05040000 is sent then, so the server resets its transfer state).
  Result<void> SdoDownload(uint8_t node, uint16_t index, uint8_t subindex, uint32_t value, int size, int timeout_ms);
  // Expedited upload; the value as unsigned 32 bit (the caller knows the object's type and width).
  Result<uint32_t> SdoUpload(uint8_t node, uint16_t index, uint8_t subindex, int timeout_ms);

  // Starts watching node's heartbeat: gone once nothing came for limit_ms (counted from now).
  void WatchHeartbeat(uint8_t node, int limit_ms);
  void UnwatchHeartbeat(uint8_t node);
  // kDeviceGone ("heartbeat lost", EMCY 0x8130) when a watched node is silent for too long.
  Result<void> CheckHeartbeat(uint8_t node) const;
  NmtState State(uint8_t node) const;
  bool BootUpSeen(uint8_t node) const;

  // Reads and dispatches frames for up to timeout_ms (returns early on a port error).
  Result<void> Pump(int timeout_ms);
  // Waits up to timeout_ms for a boot-up message from node.
  Result<void> WaitForBootUp(uint8_t node, int timeout_ms);

  std::optional<uint32_t> LastAbortCode(uint8_t node) const;
  std::optional<EmcyMessage> LastEmcy(uint8_t node) const;
  // EMCY messages received since the last call (oldest first), all nodes.
  std::deque<EmcyMessage> TakeEmcy();

 private:
  struct NodeState {
    NmtState state = NmtState::kUnknown;
    bool boot_up = false;
    std::optional<TimePoint> last_heartbeat;
    std::optional<TimePoint> watch_since;
    int limit_ms = 0;
    std::optional<can_frame> sdo_reply;
    std::optional<uint32_t> last_abort;
    std::optional<EmcyMessage> last_emcy;
  };

  void Dispatch(const can_frame& frame);
  Result<can_frame> Transact(uint8_t node, const can_frame& request, uint16_t index, uint8_t subindex, int timeout_ms,
                             const char* what);
  std::string ObjectName(uint8_t node, uint16_t index, uint8_t subindex) const;

  CanPort* port_;
  std::map<uint8_t, NodeState> nodes_;
  std::deque<EmcyMessage> emcy_;
};

}  // namespace ptzcal::drivers
