// Simulated VISCA cameras. ViscaCameraCore is the camera itself, independent of the wire: two
// command sockets (ACK, completion when the motion really finishes, so completions come out of
// order), inquiries answered at once without ACK, address set and IF_Clear, cancel, every error
// reply (length, syntax incl. zero speeds as a BRC-300 does, buffer full, cancelled, no socket,
// not executable), positions in the counts of a ViscaModel with its nibble layout, and
// VISCA-level faults (buffer full, not executable, missing or late completions, network change,
// replies from the wrong address). SimViscaCamera runs it on a pty (with the link faults of
// SimDevice); SimViscaIpCamera runs it behind a loopback UDP socket with Sony's VISCA over IP
// framing (RESET, sequence numbers echoed, a retransmitted sequence number executed once).
#pragma once

#include <array>
#include <cmath>
#include <functional>
#include <optional>
#include <map>
#include <mutex>
#include <thread>

#include "drivers/common/unique_fd.h"
#include "drivers/sim/motion.h"
#include "drivers/sim/sim_device.h"
#include "drivers/visca/visca_codec.h"
#include "drivers/visca/visca_models.h"

namespace ptzcal::drivers::sim {

struct SimViscaOptions {
  int address = 1;
  visca::ViscaModel model = *visca::FindViscaModel("evi-d70");
  double accel_factor = 6.0;  // acceleration = accel_factor * max speed per second
  double settle_s = 0.02;
  int ack_delay_ms = 1;
  bool reject_zero_speed = true;
  uint16_t model_code = 0x040E;
  std::string link_path;  // pty variant: stable symlink
};

struct ViscaFaults {
  int buffer_full_next = 0;     // the next N commands are refused with z0 60 03 FF
  int not_executable_next = 0;  // the next N commands are ACKed, then z0 6y 41 FF
  int missing_completions = 0;  // the next N completions are never sent (the socket is freed)
  int late_completion_ms = 0;   // every completion this much later
  int network_change_next = 0;  // z0 38 FF before the next N replies
  int reply_sender = 0;         // 0: our address; else answer as this camera (A0 41 FF quirk)
};

class ViscaCameraCore {
 public:
  // Emits one reply packet after delay_ms, tagged with the message it answers (IP sequence).
  using Emit = std::function<void(visca::Packet, int delay_ms, uint32_t tag)>;
  explicit ViscaCameraCore(SimViscaOptions options);

  void Handle(const visca::Packet& packet, uint32_t tag, const Emit& emit);
  void Tick(double dt_s, const Emit& emit);
  bool Busy() const;

  int32_t pan_counts() const { return static_cast<int32_t>(std::lround(pan_.position())); }
  int32_t tilt_counts() const { return static_cast<int32_t>(std::lround(tilt_.position())); }
  uint16_t zoom_raw() const { return static_cast<uint16_t>(std::lround(zoom_.position())); }
  // The true (unquantised) pose in the project's degrees, through the model's table.
  double pan_deg() const { return options_.model.pan_sign * pan_.position() / options_.model.pan_counts_per_deg; }
  double tilt_deg() const { return options_.model.tilt_sign * tilt_.position() / options_.model.tilt_counts_per_deg; }
  void SetPose(int32_t pan, int32_t tilt, uint16_t zoom);
  int busy_sockets() const;
  int max_busy_sockets() const { return max_busy_; }
  int commands_accepted() const { return accepted_; }
  std::vector<visca::Packet> commands() const { return commands_; }
  ViscaFaults faults;

 private:
  enum class Kind { kNone, kPanTilt, kZoom };
  struct Socket {
    bool busy = false;
    Kind kind = Kind::kNone;
    uint32_t tag = 0;
  };
  void Send(const Emit& emit, visca::Packet p, int delay_ms, uint32_t tag);
  void Complete(int y, const Emit& emit);
  void Inquiry(const visca::Packet& p, uint32_t tag, const Emit& emit);
  std::optional<Kind> Execute(const visca::Packet& p, bool* syntax_error);  // nullopt: immediate

  SimViscaOptions options_;
  SimAxis pan_, tilt_, zoom_;
  Socket sockets_[3];
  std::map<int, std::array<double, 3>> memory_;
  int max_busy_ = 0;
  int accepted_ = 0;
  std::vector<visca::Packet> commands_;
};

class SimViscaCamera final : public SimDevice {
 public:
  explicit SimViscaCamera(SimViscaOptions options = {});
  ~SimViscaCamera() override;

  int32_t pan_counts() const;
  int32_t tilt_counts() const;
  uint16_t zoom_raw() const;
  double pan_deg() const;  // the project's degrees through the model's table
  double tilt_deg() const;
  void SetPose(int32_t pan, int32_t tilt, uint16_t zoom = 0);
  void SetFaults(const ViscaFaults& faults);
  int max_busy_sockets() const;
  std::vector<visca::Packet> commands() const;

 protected:
  void OnBytes(std::span<const uint8_t> bytes) override;
  void OnTick(double dt_s) override;
  bool Busy() const override;

 private:
  ViscaCameraCore core_;
  visca::Framer framer_;
  ViscaCameraCore::Emit emit_;
};

class SimViscaIpCamera {
 public:
  explicit SimViscaIpCamera(SimViscaOptions options = {});
  ~SimViscaIpCamera();
  Result<void> Start();  // binds 127.0.0.1 on an ephemeral port
  void Shutdown();
  uint16_t port() const { return port_; }

  int32_t pan_counts() const;
  int32_t tilt_counts() const;
  uint16_t zoom_raw() const;
  void SetFaults(const ViscaFaults& faults);
  void DropNextDatagrams(int n);  // incoming datagrams lost (UDP is unreliable)
  int executed_sequences() const;  // messages executed (a retransmission is not executed again)
  int duplicates() const;

 private:
  void Loop();

  mutable std::mutex mutex_;
  ViscaCameraCore core_;
  UniqueFd fd_;
  UniqueFd wake_fd_;
  uint16_t port_ = 0;
  std::thread thread_;
  bool quit_ = false;
  int drop_next_ = 0;
  bool have_peer_ = false;
  std::vector<uint8_t> peer_;  // sockaddr bytes
  std::multimap<SimClock::time_point, std::vector<uint8_t>> outbox_;
  std::optional<uint32_t> last_sequence_;
  std::vector<std::vector<uint8_t>> last_replies_;
  int executed_ = 0;
  int duplicates_ = 0;
};

}  // namespace ptzcal::drivers::sim
