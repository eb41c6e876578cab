// SerialPort: a termios serial line for the Pelco-D and VISCA drivers. Raw mode (cfmakeraw,
// VMIN=1/VTIME=0, O_NONBLOCK, all framing in user space), 8N1 or the other framings the protocols
// allow, 2400..115200 baud, reads and writes bounded by monotonic deadlines through poll, complete
// writes, input flush, optional RS-485 (kernel TIOCSRS485 where the UART supports it, otherwise
// reading back and discarding our own echo), and reconnection with exponential backoff when the
// device disappears (read()==0, EIO, ENXIO, ENODEV, POLLHUP/POLLERR).
//
// Implements docs/hardware-protocols.md §1 (line settings, raw mode, RS-485 echo, USB
// re-enumeration). The path is opened again on every reconnect, so give a stable name
// (/dev/serial/by-id/..., a udev SYMLINK) and a re-enumerated adapter is found again.
#pragma once

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <termios.h>

#include "drivers/common/clock.h"
#include "drivers/common/driver_error.h"
#include "drivers/common/unique_fd.h"
#include "drivers/serial/serial_io.h"

namespace ptzcal::drivers {

enum class Parity { kNone, kEven, kOdd };

enum class Rs485Mode {
  kOff,             // RS-232, or an RS-485 adapter that switches direction and suppresses echo
  kKernel,          // TIOCSRS485 must succeed, else Open() fails
  kDiscardEcho,     // every byte we send comes back on RX: read it back, compare, discard
  kKernelElseEcho,  // TIOCSRS485 where supported, otherwise kDiscardEcho
};

struct SerialFraming {
  int data_bits = 8;  // 5..8
  Parity parity = Parity::kNone;
  int stop_bits = 1;  // 1 or 2
};

struct SerialConfig {
  std::string path;  // opened again on every reconnect: prefer /dev/serial/by-id/...
  int baud = 9600;   // 2400, 4800, 9600, 19200, 38400, 57600, 115200
  SerialFraming framing;
  Rs485Mode rs485 = Rs485Mode::kOff;
  bool assert_dtr = true;        // Sony: drive DTR of VISCA IN high (ignored where unsupported)
  int reconnect_min_ms = 20;     // first backoff after the device went away
  int reconnect_max_ms = 2000;   // backoff doubles up to this
};

// "8N1", "7E1", "8N2", ... (data bits, N/E/O, stop bits).
Result<SerialFraming> ParseFraming(std::string_view text);
std::string FormatFraming(const SerialFraming& framing);
Result<speed_t> BaudToSpeed(int baud);
Result<void> ValidateSerialConfig(const SerialConfig& config);

// The /dev/serial/by-id (or any directory's) symlink that points at device, e.g. for printing a
// stable name to put into the configuration. Empty when none points at it.
std::string FindStableAlias(const std::string& device, const std::string& by_id_dir = "/dev/serial/by-id");

class SerialPort {
 public:
  // Every deadline is a point on `clock` (which must outlive the port); its waits run on it.
  explicit SerialPort(SerialConfig config, SerialIo& io = SystemSerialIo(), Clock* clock = &MonotonicClock());
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  // Opens and configures the line. Fails with kDeviceGone when the path does not exist (yet).
  Result<void> Open();
  void Close();
  bool IsOpen() const { return fd_.valid(); }

  // Open() unless open; after a loss, retries with exponential backoff until deadline, then
  // kDeviceGone. Each successful reopen increments reconnect_count().
  Result<void> EnsureOpen(TimePoint deadline);

  // Writes every byte before the deadline (kTimeout otherwise). In echo-discard mode it then reads
  // the same number of bytes back and checks they equal what was sent (kGarbledReply on a
  // mismatch: a collision on the bus or a broken echo).
  Result<void> WriteAll(std::span<const uint8_t> bytes, TimePoint deadline);

  // Waits until at least one byte is available or the deadline passes (kTimeout), then returns
  // what is there (up to out.size()).
  Result<size_t> ReadSome(std::span<uint8_t> out, TimePoint deadline);

  // Discards everything received and not yet read (stale replies before a new transaction).
  Result<void> FlushInput();

  const SerialConfig& config() const { return config_; }
  int reconnect_count() const { return reconnect_count_; }
  bool lost() const { return lost_; }
  bool echo_discard() const { return echo_discard_; }
  int fd() const { return fd_.get(); }
  Clock& clock() const { return *clock_; }

 private:
  Error Lost(std::string what, int err);
  Result<void> Configure();
  Result<void> DiscardEcho(std::span<const uint8_t> sent, TimePoint deadline);
  Result<size_t> ReadRaw(std::span<uint8_t> out, TimePoint deadline);

  SerialConfig config_;
  SerialIo& io_;
  Clock* clock_;
  UniqueFd fd_;
  bool lost_ = false;
  bool ever_opened_ = false;
  bool echo_discard_ = false;
  int reconnect_count_ = 0;
  int backoff_ms_ = 0;
  TimePoint next_attempt_{};
  std::vector<uint8_t> pending_;  // bytes read past an echo, handed out by ReadSome first
};


}  // namespace ptzcal::drivers
