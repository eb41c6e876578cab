// CanPort: one raw SocketCAN socket (hardware-protocols.md section 4.1): acceptance filters, error
// frames enabled and decoded (bus-off, no ACK, controller problems), ENOBUFS on a full TX queue
// treated as back-pressure with a bounded backoff, and a timeout on every wait. CANopen
// (canopen.h) sits on top; docs/hardware.md shows how to run it on vcan.
#pragma once

#include <linux/can.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "drivers/can/can_io.h"
#include "drivers/common/clock.h"
#include "drivers/common/driver_error.h"

namespace ptzcal::drivers {

struct CanPortOptions {
  std::string interface = "can0";
  // Acceptance filters (id, mask); empty = receive every frame.
  std::vector<can_filter> filters;
  // Error classes delivered as error frames (CAN_ERR_* of linux/can/error.h). Bus errors are left
  // out by default: they "may flood".
  uint32_t error_mask = 0;  // 0 = the default set below (kDefaultErrorMask)
  int tx_backoff_max_ms = 16;  // ENOBUFS backoff doubles from 1 ms up to this
};

// Error classes subscribed to unless options say otherwise: TX timeout, lost arbitration,
// controller, protocol, transceiver, no ACK, bus-off, restarted.
uint32_t DefaultCanErrorMask();

// A decoded error frame.
struct CanBusError {
  uint32_t classes = 0;   // can_id & CAN_ERR_MASK
  uint8_t controller = 0; // data[1]: CAN_ERR_CRTL_* (RX/TX overflow, warning, passive, active)
  uint8_t protocol = 0;   // data[2]: CAN_ERR_PROT_*
  uint8_t transceiver = 0;  // data[4]: CAN_ERR_TRX_*
  bool bus_off = false;
  bool no_ack = false;
  bool error_passive = false;
  bool restarted = false;
  std::string description;  // "bus-off; no ACK on transmission"
};

// false when the frame is not an error frame (CAN_ERR_FLAG clear).
std::optional<CanBusError> DecodeErrorFrame(const can_frame& frame);

// "705 [1] 05", as candump writes it.
std::string FormatFrame(const can_frame& frame);
can_frame MakeFrame(uint32_t id, std::initializer_list<uint8_t> data);

struct CanPortStats {
  uint64_t tx_frames = 0;
  uint64_t rx_frames = 0;
  uint64_t tx_retries = 0;   // writes that met ENOBUFS/EAGAIN and were retried
  uint64_t error_frames = 0;
  uint64_t bus_off = 0;
  uint64_t no_ack = 0;
  uint64_t controller_problems = 0;
  uint64_t ignored_frames = 0;  // extended, RTR or malformed records
};

class CanPort {
 public:
  // `io` and `clock` are borrowed and must outlive this object; nullptr = the real system calls,
  // the real monotonic clock. Every timeout runs on the clock.
  explicit CanPort(CanPortOptions options, CanIo* io = nullptr, Clock* clock = nullptr);
  ~CanPort();
  CanPort(const CanPort&) = delete;
  CanPort& operator=(const CanPort&) = delete;

  Result<void> Open();
  void Close();
  bool IsOpen() const { return fd_ >= 0; }
  const std::string& Interface() const { return options_.interface; }

  // Sends one frame; ENOBUFS/EAGAIN are retried with backoff until timeout_ms (kBusy then).
  Result<void> Send(const can_frame& frame, int timeout_ms);
  // The next 11-bit data frame, waiting at most timeout_ms (kTimeout). Error frames are decoded,
  // counted and kept in LastBusError(); bus-off returns kDeviceGone.
  Result<can_frame> Receive(int timeout_ms);

  const std::optional<CanBusError>& LastBusError() const { return last_error_; }
  const CanPortStats& Stats() const { return stats_; }
  Clock& clock() const { return *clock_; }

 private:
  CanPortOptions options_;
  CanIo* io_;
  Clock* clock_;
  int fd_ = -1;
  CanPortStats stats_;
  std::optional<CanBusError> last_error_;
};

}  // namespace ptzcal::drivers
