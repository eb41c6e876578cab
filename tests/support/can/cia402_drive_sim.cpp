#include "tests/support/can/cia402_drive_sim.h"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace ptzcal::testing {
namespace {

using Clock = std::chrono::steady_clock;

constexpr uint32_t kAbortNoObject = 0x06020000;
constexpr uint32_t kAbortNoSubindex = 0x06090011;
constexpr uint32_t kAbortReadOnly = 0x06010002;
constexpr uint32_t kAbortLengthHigh = 0x06070012;
constexpr uint32_t kAbortLengthLow = 0x06070013;
constexpr uint32_t kAbortRange = 0x06090030;
constexpr uint32_t kAbortTooHigh = 0x06090031;
constexpr uint32_t kAbortCommand = 0x05040001;

can_frame Frame(uint32_t id, std::initializer_list<uint8_t> bytes) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<uint8_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), f.data);
  return f;
}

// Object sizes in bytes, 0 = no such object; `writable` set for rw objects.
int ObjectSize(uint16_t index, uint8_t sub, bool* writable, bool* index_exists) {
  *writable = false;
  *index_exists = true;
  switch (index) {
    case 0x1000: return sub == 0 ? 4 : 0;
    case 0x1001: return sub == 0 ? 1 : 0;
    case 0x1017: *writable = true; return sub == 0 ? 2 : 0;
    case 0x1018: return sub == 1 ? 4 : 0;
    case 0x603F: return sub == 0 ? 2 : 0;
    case 0x6040: *writable = true; return sub == 0 ? 2 : 0;
    case 0x6041: return sub == 0 ? 2 : 0;
    case 0x6060: *writable = true; return sub == 0 ? 1 : 0;
    case 0x6061: return sub == 0 ? 1 : 0;
    case 0x6064:
    case 0x606C: return sub == 0 ? 4 : 0;
    case 0x607A:
    case 0x6081:
    case 0x6083:
    case 0x6084: *writable = true; return sub == 0 ? 4 : 0;
    case 0x6502: return sub == 0 ? 4 : 0;
    default: *index_exists = false; return 0;
  }
}

}  // namespace

Cia402DriveSim::Cia402DriveSim(int bus_fd, std::vector<SimNodeOptions> nodes) : fd_(bus_fd) {
  ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
  for (const auto& o : nodes) {
    Node n;
    n.opt = o;
    n.position = o.initial_position;
    n.target = o.initial_position;
    n.target_register = o.initial_position;
    nodes_[o.node] = std::move(n);
  }
}

Cia402DriveSim::~Cia402DriveSim() { Stop(); }

void Cia402DriveSim::Start() {
  if (running_) return;
  {
    std::lock_guard lock(mu_);
    for (auto& [id, n] : nodes_) {
      SendLocked(Frame(0x700 + id, {0x00}));  // boot-up
      n.nmt = 0x7F;
      if (n.opt.start_in_fault) {
        n.state = State::kFault;
        n.error_code = n.opt.initial_fault_code;
        n.error_register = 0x03;
        SendEmcyLocked(n, n.error_code);
      }
    }
  }
  running_ = true;
  thread_ = std::thread([this] { Run(); });
}

void Cia402DriveSim::Stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

void Cia402DriveSim::Run() {
  auto last = Clock::now();
  while (running_) {
    pollfd pfd{fd_, POLLIN, 0};
    ::poll(&pfd, 1, 1);
    std::lock_guard lock(mu_);
    for (int i = 0; i < 64; ++i) {
      can_frame f{};
      const ssize_t n = ::read(fd_, &f, sizeof(f));
      if (n != static_cast<ssize_t>(sizeof(f))) break;
      ++frames_received_;
      HandleLocked(f);
    }
    const auto now = Clock::now();
    TickLocked(now, std::chrono::duration<double>(now - last).count());
    last = now;
  }
}

void Cia402DriveSim::SendLocked(const can_frame& frame) { (void)!::write(fd_, &frame, sizeof(frame)); }

void Cia402DriveSim::SendEmcyLocked(Node& n, uint16_t code) {
  if (n.silent) return;
  SendLocked(Frame(0x080 + n.opt.node, {static_cast<uint8_t>(code & 0xFF), static_cast<uint8_t>(code >> 8), n.error_register,
                                        0, 0, 0, 0, 0}));
}

void Cia402DriveSim::HandleLocked(const can_frame& f) {
  if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) != 0) return;
  const uint32_t id = f.can_id & CAN_SFF_MASK;
  if (id == 0x000 && f.len >= 2) {
    for (auto& [nid, n] : nodes_) {
      if (f.data[1] != 0 && f.data[1] != nid) continue;
      switch (f.data[0]) {
        case 0x01: n.nmt = 0x05; break;
        case 0x02: n.nmt = 0x04; break;
        case 0x80: n.nmt = 0x7F; break;
        case 0x81:
        case 0x82:
          if (f.data[0] == 0x81) {
            EnterLocked(n, State::kSwitchOnDisabled);
            n.heartbeat_ms = 0;
          }
          if (!n.silent) SendLocked(Frame(0x700 + nid, {0x00}));
          n.nmt = 0x7F;
          break;
        default: break;
      }
    }
    return;
  }
  if ((id & 0x780) == 0x600) {
    auto it = nodes_.find(static_cast<uint8_t>(id & 0x7F));
    if (it != nodes_.end()) HandleSdoLocked(it->second, f);
  }
}

void Cia402DriveSim::HandleSdoLocked(Node& n, const can_frame& f) {
  const uint8_t cs = f.data[0];
  const uint16_t index = static_cast<uint16_t>(f.data[1] | (f.data[2] << 8));
  const uint8_t sub = f.data[3];
  const uint32_t payload = static_cast<uint32_t>(f.data[4] | (f.data[5] << 8) | (f.data[6] << 16)) |
                           (static_cast<uint32_t>(f.data[7]) << 24);
  if (cs == 0x80) {
    n.events.push_back({SimSdoEvent::Kind::kAbortFromClient, index, sub, 0, payload});
    return;
  }
  if (n.silent || n.nmt == 0x04) return;  // no SDO in NMT stopped
  const uint32_t reply_id = 0x580 + n.opt.node;
  auto abort = [&](uint32_t code, SimSdoEvent::Kind kind, uint32_t value) {
    n.events.push_back({kind, index, sub, value, code});
    SendLocked(Frame(reply_id, {0x80, f.data[1], f.data[2], sub, static_cast<uint8_t>(code & 0xFF),
                                static_cast<uint8_t>((code >> 8) & 0xFF), static_cast<uint8_t>((code >> 16) & 0xFF),
                                static_cast<uint8_t>(code >> 24)}));
  };
  bool writable = false, index_exists = false;
  const int size = ObjectSize(index, sub, &writable, &index_exists);
  const bool is_upload = cs == 0x40;
  const bool is_download = (cs & 0xE0) == 0x20 && (cs & 0x02) != 0;
  const SimSdoEvent::Kind kind = is_upload ? SimSdoEvent::Kind::kRead : SimSdoEvent::Kind::kWrite;
  if (!is_upload && !is_download) return abort(kAbortCommand, kind, 0);
  if (auto r = n.rejections.find({index, sub}); r != n.rejections.end()) return abort(r->second, kind, payload);
  if (size == 0) return abort(index_exists ? kAbortNoSubindex : kAbortNoObject, kind, payload);

  if (is_upload) {
    uint32_t v = 0;
    switch (index) {
      case 0x1000: v = 0x00020192; break;
      case 0x1001: v = n.error_register; break;
      case 0x1017: v = n.heartbeat_ms; break;
      case 0x1018: v = 0x0000ABCD; break;
      case 0x603F: v = n.error_code; break;
      case 0x6040: v = n.controlword; break;
      case 0x6041: v = StatuswordLocked(n); break;
      case 0x6060:
      case 0x6061: v = static_cast<uint8_t>(n.mode); break;
      case 0x6064: v = static_cast<uint32_t>(static_cast<int32_t>(std::lround(n.position))); break;
      case 0x606C: v = static_cast<uint32_t>(static_cast<int32_t>(std::lround(n.speed))); break;
      case 0x607A: v = static_cast<uint32_t>(n.target_register); break;
      case 0x6081: v = n.profile_velocity; break;
      case 0x6083: v = n.acceleration; break;
      case 0x6084: v = n.deceleration; break;
      case 0x6502: v = 0x00000025; break;
      default: break;
    }
    n.events.push_back({kind, index, sub, v, 0});
    const uint8_t rcs = static_cast<uint8_t>(0x43 | ((4 - size) << 2));
    SendLocked(Frame(reply_id, {rcs, f.data[1], f.data[2], sub, static_cast<uint8_t>(v & 0xFF),
                                static_cast<uint8_t>(size > 1 ? (v >> 8) & 0xFF : 0),
                                static_cast<uint8_t>(size > 2 ? (v >> 16) & 0xFF : 0),
                                static_cast<uint8_t>(size > 3 ? v >> 24 : 0)}));
    return;
  }

  if (!writable) return abort(kAbortReadOnly, kind, payload);
  if ((cs & 0x01) != 0) {
    const int n_bytes = 4 - ((cs >> 2) & 0x03);
    if (n_bytes > size) return abort(kAbortLengthHigh, kind, payload);
    if (n_bytes < size) return abort(kAbortLengthLow, kind, payload);
  }
  const uint32_t value = size == 4 ? payload : payload & ((1u << (8 * size)) - 1);
  switch (index) {
    case 0x1017:
      n.heartbeat_ms = static_cast<uint16_t>(value);
      n.next_heartbeat = Clock::now() + std::chrono::milliseconds(n.heartbeat_ms);
      break;
    case 0x6060: {
      const int8_t m = static_cast<int8_t>(value);
      if (m != 1 && m != 3 && m != 6) return abort(kAbortRange, kind, value);
      n.mode = m;
      break;
    }
    case 0x607A: n.target_register = static_cast<int32_t>(value); break;
    case 0x6081:
      if (value > n.opt.max_velocity_cps) return abort(kAbortTooHigh, kind, value);
      n.profile_velocity = value;
      break;
    case 0x6083: n.acceleration = value; break;
    case 0x6084: n.deceleration = value; break;
    case 0x6040: break;
    default: break;
  }
  n.events.push_back({kind, index, sub, value, 0});
  if (index == 0x6040) {
    n.controlwords.push_back(static_cast<uint16_t>(value));
    OnControlwordLocked(n, static_cast<uint16_t>(value));
  }
  SendLocked(Frame(reply_id, {0x60, f.data[1], f.data[2], sub, 0, 0, 0, 0}));
}

void Cia402DriveSim::EnterLocked(Node& n, State s) {
  n.state = s;
  if (s == State::kOperationEnabled) {
    n.ack = n.opt.ack_high_after_enable;
    n.target = static_cast<int32_t>(std::lround(n.position));
  }
  if (s != State::kOperationEnabled && s != State::kQuickStop) {
    n.moving = false;
    n.speed = 0.0;
    n.pending_ack.reset();
  }
}

void Cia402DriveSim::OnControlwordLocked(Node& n, uint16_t cw) {
  const uint16_t prev = n.controlword;
  n.controlword = cw;
  if (n.state == State::kFault) {
    if ((cw & 0x80) != 0 && (prev & 0x80) == 0) {  // rising edge of fault reset
      n.error_code = 0;
      n.error_register = 0;
      EnterLocked(n, State::kSwitchOnDisabled);
      SendEmcyLocked(n, 0x0000);
    }
    return;
  }
  if (n.state == State::kFaultReaction || n.state == State::kNotReady) return;
  const bool enable_voltage = (cw & 0x02) != 0;
  const bool quick_stop = enable_voltage && (cw & 0x04) == 0;
  const bool shutdown = (cw & 0x87) == 0x06;
  const bool switch_on = (cw & 0x8F) == 0x07;
  const bool enable_op = (cw & 0x8F) == 0x0F;
  if (!enable_voltage) {
    EnterLocked(n, State::kSwitchOnDisabled);
  } else if (quick_stop) {
    if (n.state == State::kOperationEnabled) {
      n.state = State::kQuickStop;  // decelerates in TickLocked, then switch on disabled (option code 2)
      n.pending_ack.reset();
    } else if (n.state != State::kQuickStop) {
      EnterLocked(n, State::kSwitchOnDisabled);
    }
  } else if (shutdown) {
    if (n.state == State::kSwitchOnDisabled || n.state == State::kSwitchedOn || n.state == State::kOperationEnabled)
      EnterLocked(n, State::kReady);
  } else if (switch_on) {
    if (n.state == State::kReady || n.state == State::kOperationEnabled) EnterLocked(n, State::kSwitchedOn);
  } else if (enable_op) {
    if (n.state == State::kSwitchedOn) EnterLocked(n, State::kOperationEnabled);
  }
  if (n.state != State::kOperationEnabled || n.mode != 1) return;
  // Profile position: bit 4 rising edge = new set-point, falling edge releases the acknowledge.
  const bool rise = (cw & 0x10) != 0 && (prev & 0x10) == 0;
  const bool fall = (cw & 0x10) == 0 && (prev & 0x10) != 0;
  if ((cw & 0x10) == 0) n.ack = false;  // the drive releases the acknowledge while bit 4 is low
  if (fall) n.pending_ack.reset();       // dropped before it was acknowledged: the set-point is lost
  if (rise && !n.ack) {
    n.pending_target = (cw & 0x40) != 0 ? n.target + n.target_register : n.target_register;
    n.pending_ack = Clock::now() + std::chrono::milliseconds(n.opt.ack_delay_ms);
    if (n.opt.ack_delay_ms == 0) TickLocked(Clock::now(), 0.0);
  }
}

uint16_t Cia402DriveSim::StatuswordLocked(const Node& n) const {
  uint16_t sw = 0;
  switch (n.state) {
    case State::kNotReady: sw = 0x0000; break;
    case State::kSwitchOnDisabled: sw = 0x0040; break;
    case State::kReady: sw = 0x0031; break;
    case State::kSwitchedOn: sw = 0x0033; break;
    case State::kOperationEnabled: sw = 0x0037; break;
    case State::kQuickStop: sw = 0x0017; break;
    case State::kFaultReaction: sw = 0x001F; break;
    case State::kFault: sw = 0x0008; break;
  }
  sw |= 0x0200;  // remote
  if ((n.state == State::kOperationEnabled || n.state == State::kQuickStop) && !n.moving && !n.pending_ack) sw |= 0x0400;
  if (n.ack) sw |= 0x1000;
  return sw;
}

void Cia402DriveSim::TickLocked(Clock::time_point now, double dt) {
  for (auto& [id, n] : nodes_) {
    if (n.pending_ack && now >= *n.pending_ack && n.state == State::kOperationEnabled) {
      n.pending_ack.reset();
      n.ack = true;
      n.target = n.pending_target;
      n.moving = std::lround(n.position) != n.target || n.speed != 0.0;
      if (!n.moving) n.position = n.target;
      ++n.accepted;
    }
    if (n.state == State::kFaultReaction && now >= n.fault_reaction_end) EnterLocked(n, State::kFault);
    if (n.moving && dt > 0.0) {
      if (n.state == State::kQuickStop) {
        n.speed = std::max(0.0, n.speed - 4.0 * n.deceleration * dt);
        const double dir = n.target > n.position ? 1.0 : -1.0;
        n.position += dir * n.speed * dt;
        if (n.speed == 0.0) n.moving = false;
      } else {
        const double dist = n.target - n.position;
        const double dir = dist > 0 ? 1.0 : -1.0;
        const double brake = std::sqrt(2.0 * n.deceleration * std::abs(dist));
        const double want = std::min<double>({static_cast<double>(n.profile_velocity), brake, n.speed + n.acceleration * dt});
        n.speed = std::max(want, std::min<double>(n.profile_velocity, 1.0 * n.acceleration * dt));
        const double step = n.speed * dt;
        if (step >= std::abs(dist)) {
          n.position = n.target;
          n.speed = 0.0;
          n.moving = false;
        } else {
          n.position += dir * step;
        }
      }
    }
    if (n.state == State::kQuickStop && !n.moving) EnterLocked(n, State::kSwitchOnDisabled);
    if (n.heartbeat_ms > 0 && n.heartbeat_on && !n.silent && now >= n.next_heartbeat) {
      SendLocked(Frame(0x700 + id, {n.nmt}));
      n.next_heartbeat = now + std::chrono::milliseconds(n.heartbeat_ms);
    }
  }
}

void Cia402DriveSim::InjectFault(uint8_t node, uint16_t code) {
  std::lock_guard lock(mu_);
  Node& n = nodes_.at(node);
  n.error_code = code;
  n.error_register = 0x03;  // generic + current
  n.moving = false;
  n.speed = 0.0;
  n.state = State::kFaultReaction;
  n.fault_reaction_end = Clock::now() + std::chrono::milliseconds(5);
  SendEmcyLocked(n, code);
}

void Cia402DriveSim::SetHeartbeatEnabled(uint8_t node, bool on) {
  std::lock_guard lock(mu_);
  nodes_.at(node).heartbeat_on = on;
}
void Cia402DriveSim::SetSilent(uint8_t node, bool silent) {
  std::lock_guard lock(mu_);
  nodes_.at(node).silent = silent;
}
void Cia402DriveSim::RejectAccess(uint8_t node, uint16_t index, uint8_t subindex, uint32_t abort_code) {
  std::lock_guard lock(mu_);
  nodes_.at(node).rejections[{index, subindex}] = abort_code;
}
void Cia402DriveSim::SendRaw(const can_frame& frame) {
  std::lock_guard lock(mu_);
  SendLocked(frame);
}

const Cia402DriveSim::Node& Cia402DriveSim::At(uint8_t node) const { return nodes_.at(node); }

std::vector<SimSdoEvent> Cia402DriveSim::Events(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).events;
}
std::vector<uint16_t> Cia402DriveSim::Controlwords(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).controlwords;
}
int32_t Cia402DriveSim::PositionCounts(uint8_t node) const {
  std::lock_guard lock(mu_);
  return static_cast<int32_t>(std::lround(At(node).position));
}
uint16_t Cia402DriveSim::StatuswordOf(uint8_t node) const {
  std::lock_guard lock(mu_);
  return StatuswordLocked(At(node));
}
bool Cia402DriveSim::Moving(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).moving;
}
int Cia402DriveSim::AcceptedSetPoints(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).accepted;
}
uint16_t Cia402DriveSim::HeartbeatMs(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).heartbeat_ms;
}
uint8_t Cia402DriveSim::NmtStateOf(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).nmt;
}
uint32_t Cia402DriveSim::ProfileVelocity(uint8_t node) const {
  std::lock_guard lock(mu_);
  return At(node).profile_velocity;
}
int Cia402DriveSim::FramesReceived() const {
  std::lock_guard lock(mu_);
  return frames_received_;
}

bool Cia402DriveSim::WaitFor(const std::function<bool()>& pred, int timeout_ms) {
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  while (!pred()) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

int OpenRawCanSocket(const std::string& interface) {
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) return -errno;
  const unsigned index = ::if_nametoindex(interface.c_str());
  if (index == 0) {
    const int err = errno;
    ::close(fd);
    return -err;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    ::close(fd);
    return -err;
  }
  return fd;
}

}  // namespace ptzcal::testing
