// Cia402DriveSim: CiA 402 servo drives on the far end of a CAN bus (the socketpair of FakeCanIo,
// or a raw socket on vcan0), for testing the CANopen master and the pan-tilt driver without
// hardware. Each simulated node has an object dictionary served over expedited SDO (with the
// abort codes of CiA 301), NMT states with boot-up and a heartbeat producer (0x1017), the CiA 402
// power state machine driven by the controlword, profile position mode with the set-point
// handshake (bit 4 edge latches 0x607A, bit 12 acknowledges, bit 10 target reached), a motion
// model (trapezoidal: profile velocity, acceleration, deceleration), quick stop, faults with EMCY,
// and knobs for the failures real drives show (late or stuck set-point acknowledge, silence, lost
// heartbeat, SDO aborts). It runs its own thread; every accessor is thread-safe.
#pragma once

#include <linux/can.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace ptzcal::testing {

struct SimNodeOptions {
  uint8_t node = 0;
  int32_t initial_position = 0;
  bool start_in_fault = false;
  uint16_t initial_fault_code = 0x2310;  // continuous over-current
  bool ack_high_after_enable = false;   // set-point acknowledge already high (canopen #678)
  int ack_delay_ms = 0;                 // set-point acknowledge rises this late; bit 4 must stay up
  uint32_t max_velocity_cps = 2'000'000;  // the drive's own limit on 0x6081
};

struct SimSdoEvent {
  enum class Kind { kRead, kWrite, kAbortFromClient };
  Kind kind = Kind::kRead;
  uint16_t index = 0;
  uint8_t subindex = 0;
  uint32_t value = 0;       // written, or answered
  uint32_t abort_code = 0;  // the server's abort (0: none), or the client's abort code
};

class Cia402DriveSim {
 public:
  // `bus_fd` is borrowed (FakeCanIo::BusFd() or a vcan socket) and is made non-blocking.
  Cia402DriveSim(int bus_fd, std::vector<SimNodeOptions> nodes);
  ~Cia402DriveSim();
  Cia402DriveSim(const Cia402DriveSim&) = delete;
  Cia402DriveSim& operator=(const Cia402DriveSim&) = delete;

  void Start();  // sends the boot-up messages and runs the drives
  void Stop();

  // Knobs.
  void InjectFault(uint8_t node, uint16_t code);   // fault reaction, then fault; EMCY sent
  void SetHeartbeatEnabled(uint8_t node, bool on);  // off: the node stops beating, still answers SDO
  void SetSilent(uint8_t node, bool silent);        // the node neither answers nor sends anything
  void RejectAccess(uint8_t node, uint16_t index, uint8_t subindex, uint32_t abort_code);
  void SendRaw(const can_frame& frame);             // e.g. an error frame

  // Observations.
  std::vector<SimSdoEvent> Events(uint8_t node) const;
  std::vector<uint16_t> Controlwords(uint8_t node) const;  // every value written to 0x6040
  int32_t PositionCounts(uint8_t node) const;
  uint16_t StatuswordOf(uint8_t node) const;
  bool Moving(uint8_t node) const;
  int AcceptedSetPoints(uint8_t node) const;
  uint16_t HeartbeatMs(uint8_t node) const;
  uint8_t NmtStateOf(uint8_t node) const;
  uint32_t ProfileVelocity(uint8_t node) const;
  int FramesReceived() const;

  // Waits at most timeout_ms for pred() (evaluated under no lock; use the accessors).
  static bool WaitFor(const std::function<bool()>& pred, int timeout_ms);

 private:
  enum class State { kNotReady, kSwitchOnDisabled, kReady, kSwitchedOn, kOperationEnabled, kQuickStop, kFaultReaction, kFault };
  struct Node {
    SimNodeOptions opt;
    uint8_t nmt = 0x7F;
    State state = State::kSwitchOnDisabled;
    uint16_t controlword = 0;
    int8_t mode = 0;
    int32_t target_register = 0;  // 0x607A
    uint32_t profile_velocity = 10000, acceleration = 100000, deceleration = 100000;
    uint16_t heartbeat_ms = 0;
    uint16_t error_code = 0;
    uint8_t error_register = 0;
    double position = 0.0, speed = 0.0;  // counts, counts/s (magnitude)
    int32_t target = 0;
    bool moving = false;
    bool ack = false;
    std::optional<std::chrono::steady_clock::time_point> pending_ack;
    int32_t pending_target = 0;
    std::chrono::steady_clock::time_point fault_reaction_end{};
    std::chrono::steady_clock::time_point next_heartbeat{};
    bool heartbeat_on = true;
    bool silent = false;
    int accepted = 0;
    std::map<std::pair<uint16_t, uint8_t>, uint32_t> rejections;
    std::vector<SimSdoEvent> events;
    std::vector<uint16_t> controlwords;
  };

  void Run();
  void HandleLocked(const can_frame& frame);
  void HandleSdoLocked(Node& n, const can_frame& frame);
  void OnControlwordLocked(Node& n, uint16_t cw);
  void EnterLocked(Node& n, State s);
  void TickLocked(std::chrono::steady_clock::time_point now, double dt);
  uint16_t StatuswordLocked(const Node& n) const;
  void SendLocked(const can_frame& frame);
  void SendEmcyLocked(Node& n, uint16_t code);
  const Node& At(uint8_t node) const;

  int fd_;
  mutable std::mutex mu_;
  std::map<uint8_t, Node> nodes_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  int frames_received_ = 0;
};

// A raw CAN socket bound to `interface` (for the vcan runs), or -errno when there is none.
int OpenRawCanSocket(const std::string& interface);

}  // namespace ptzcal::testing
