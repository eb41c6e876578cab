// ViscaDriver: the PtzDriver for Sony VISCA cameras over a ViscaTransport (serial or UDP). It
// initialises the chain (address set and IF_Clear, broadcast, on serial; a RESET over IP), keeps
// at most two commands in flight (the camera's two sockets), tracks them per socket so ACKs and
// completions may arrive interleaved and out of order, tolerates completions for empty sockets,
// sends inquiries (answered without ACK) only when no command awaits its ACK, bounds every wait,
// resends once after "buffer full", retransmits with the same sequence number over IP, never
// sends a zero speed (even in Stop), converts units through per-model tables, and re-initialises
// after a reconnect or a network-change message. A Stop never waits behind two busy sockets: the
// older command is cancelled first.
//
// Implements docs/hardware-protocols.md §3 (3.2 init, 3.3 sockets and errors, 3.7
// units, 3.8 IP, 3.10 pitfalls) and §7.2-7.5.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/ptz_driver.h"
#include "drivers/visca/visca_codec.h"
#include "drivers/visca/visca_models.h"
#include "drivers/visca/visca_transport.h"

namespace ptzcal::drivers {

struct ViscaOptions {
  int address = 1;
  visca::ViscaModel model;
  int ack_timeout_ms = 200;          // ACK arrives in tens of ms (BRC-300: 22 ms at 9600 baud)
  int inquiry_timeout_ms = 300;
  int completion_timeout_ms = 15000; // long moves complete late (pysca allows 30 s)
  int reconnect_wait_ms = 1000;
  int ip_retransmits = 3;            // over IP, resend the same message this often on silence
  int inquiry_retries = 1;           // on serial, inquiries (idempotent) are resent after silence
  bool accept_any_sender = true;     // some PTZOptics firmware answers as camera 2 (A0 41 FF)
  int idle_poll_ms = 30;             // WaitIdle after a continuous drive: position poll period
};

class ViscaDriver final : public PtzDriver {
 public:
  ViscaDriver(std::unique_ptr<visca::ViscaTransport> transport, ViscaOptions options);
  ~ViscaDriver() override;

  std::string Name() const override;
  Result<void> Open() override;
  void Close() override;
  bool IsOpen() const override;
  PtzCapabilities Capabilities() const override;
  Result<void> MoveAbsolute(const AbsoluteMove& move) override;
  Result<void> MoveRelative(const RelativeMove& move) override;
  Result<void> MoveContinuous(const ContinuousMove& move) override;
  Result<void> Stop() override;
  Result<void> Home() override;
  Result<PtzPosition> Position() override;
  Result<void> WaitIdle(int timeout_ms) override;

  Result<void> RecallPreset(int preset);
  Result<void> StorePreset(int preset);

  // Statistics for tests and logs.
  int in_flight() const { return static_cast<int>(pending_.size()); }
  int unmatched_completions() const { return unmatched_completions_; }
  int reinitialisations() const { return inits_; }
  visca::ViscaTransport& transport() { return *transport_; }
  // The transport's clock: every timeout of the driver runs on it.
  Clock& clock() const { return transport_->clock(); }

 private:
  struct Pending {
    int id = 0;
    int socket = 0;  // 0 until ACKed
    std::string what;
    TimePoint sent;  // completion_timeout_ms counts from here
  };

  Result<void> Ready();
  Result<void> Init();
  // Sends a command, waits for its ACK (or an immediate completion) and returns its id.
  Result<int> Command(const visca::Packet& packet, const std::string& what);
  Result<void> WaitCompleted(int id, TimePoint deadline);
  Result<visca::Reply> Inquire(const visca::Packet& packet);
  // Receives and dispatches one reply; returns it for the caller to look at.
  Result<visca::Reply> ReceiveOne(TimePoint deadline);
  void Dispatch(const visca::Reply& reply);
  Result<void> MakeRoom(TimePoint deadline);
  Result<void> FailIfErrored(int id);
  uint8_t PanSpeed(double fraction) const;
  uint8_t TiltSpeed(double fraction) const;

  std::unique_ptr<visca::ViscaTransport> transport_;
  ViscaOptions options_;
  bool opened_ = false;
  bool need_init_ = true;
  std::vector<Pending> pending_;
  std::vector<std::pair<int, Error>> failed_;  // commands that ended in an error reply
  int next_id_ = 1;
  int unmatched_completions_ = 0;
  int inits_ = 0;
  bool continuous_ = false;
};

// Builds a ViscaDriver on a serial line (SerialConfig) or on UDP.
std::unique_ptr<ViscaDriver> MakeSerialViscaDriver(SerialConfig serial, ViscaOptions options);
std::unique_ptr<ViscaDriver> MakeUdpViscaDriver(visca::UdpOptions udp, ViscaOptions options);

}  // namespace ptzcal::drivers
