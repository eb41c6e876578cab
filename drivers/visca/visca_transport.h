// ViscaTransport: how VISCA packets travel. The same codec and driver run over a serial line
// (SerialPort + Framer, packets delimited by FF) and over Sony's VISCA over IP (UDP, default port
// 52381, an 8-byte header with payload type, length and a sequence number the camera echoes;
// retransmission reuses the sequence number). hardware-protocols.md §3.1, §3.8.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "drivers/common/driver_error.h"
#include "drivers/common/unique_fd.h"
#include "drivers/serial/serial_port.h"
#include "drivers/visca/visca_codec.h"

namespace ptzcal::drivers::visca {

class ViscaTransport {
 public:
  virtual ~ViscaTransport() = default;
  virtual std::string Name() const = 0;
  virtual Result<void> Open() = 0;
  virtual void Close() = 0;
  virtual bool IsOpen() const = 0;
  // Reopens a lost link within the deadline; true when it was (re)opened just now, so the
  // driver must run its initialisation again.
  virtual Result<bool> EnsureOpen(TimePoint deadline) = 0;
  virtual Result<void> Send(const Packet& packet) = 0;
  // Sends the last packet again, as the same message (same sequence number over IP).
  virtual Result<void> Retransmit() = 0;
  // The next packet from the camera, or kTimeout at the deadline.
  virtual Result<Packet> Receive(TimePoint deadline) = 0;
  virtual void DropInput() = 0;  // stale bytes/datagrams before a new transaction
  virtual bool is_ip() const = 0;
  // The clock every deadline given to this transport is a point on (the driver's clock too).
  virtual Clock& clock() const = 0;
};

class SerialViscaTransport final : public ViscaTransport {
 public:
  explicit SerialViscaTransport(SerialConfig config, SerialIo& io = SystemSerialIo(), Clock* clock = &MonotonicClock());
  std::string Name() const override { return port_.config().path; }
  Result<void> Open() override;
  void Close() override { port_.Close(); }
  bool IsOpen() const override { return port_.IsOpen(); }
  Result<bool> EnsureOpen(TimePoint deadline) override;
  Result<void> Send(const Packet& packet) override;
  Result<void> Retransmit() override { return Send(last_); }
  Result<Packet> Receive(TimePoint deadline) override;
  void DropInput() override;
  bool is_ip() const override { return false; }
  Clock& clock() const override { return port_.clock(); }
  SerialPort& port() { return port_; }

 private:
  SerialPort port_;
  Framer framer_;
  Packet last_;
};

struct UdpOptions {
  std::string host = "127.0.0.1";  // numeric IPv4 or a name getaddrinfo resolves
  uint16_t port = kDefaultIpPort;
  int reset_timeout_ms = 200;
};

class UdpViscaTransport final : public ViscaTransport {
 public:
  explicit UdpViscaTransport(UdpOptions options, Clock* clock = &MonotonicClock());
  std::string Name() const override { return options_.host + ":" + std::to_string(options_.port); }
  Result<void> Open() override;  // connects and sends the control RESET (sequence 0)
  void Close() override { fd_.reset(); }
  bool IsOpen() const override { return fd_.valid(); }
  Result<bool> EnsureOpen(TimePoint deadline) override;
  Result<void> Send(const Packet& packet) override;
  Result<void> Retransmit() override;
  Result<Packet> Receive(TimePoint deadline) override;
  void DropInput() override;
  bool is_ip() const override { return true; }
  Clock& clock() const override { return *clock_; }
  uint32_t sequence() const { return sequence_; }
  int retransmissions() const { return retransmissions_; }

 private:
  Result<void> SendDatagram(const std::vector<uint8_t>& d);
  Result<std::vector<uint8_t>> ReceiveDatagram(TimePoint deadline);

  UdpOptions options_;
  Clock* clock_;
  UniqueFd fd_;
  uint32_t sequence_ = 0;
  std::vector<uint8_t> last_datagram_;
  int retransmissions_ = 0;
};

}  // namespace ptzcal::drivers::visca
