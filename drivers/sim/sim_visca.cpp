#include "drivers/sim/sim_visca.h"

#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace ptzcal::drivers::sim {
namespace {

using visca::ErrorCode;
using visca::Packet;

AxisParams Params(double counts_per_s, double lo, double hi, double accel_factor, double settle_s) {
  AxisParams p;
  p.max_speed = counts_per_s;
  p.accel = counts_per_s * accel_factor;
  p.min = std::min(lo, hi);
  p.max = std::max(lo, hi);
  p.settle_s = settle_s;
  return p;
}

double CountsPerS(double dps, double counts_per_deg) { return (dps > 0 ? dps : 100.0) * counts_per_deg; }

}  // namespace

ViscaCameraCore::ViscaCameraCore(SimViscaOptions o)
    : options_(std::move(o)),
      pan_(Params(CountsPerS(options_.model.max_pan_dps, options_.model.pan_counts_per_deg), options_.model.pan_min,
                  options_.model.pan_max, options_.accel_factor, options_.settle_s)),
      tilt_(Params(CountsPerS(options_.model.max_tilt_dps, options_.model.tilt_counts_per_deg), options_.model.tilt_min,
                   options_.model.tilt_max, options_.accel_factor, options_.settle_s)),
      zoom_(Params(options_.model.zoom_max * 0.5, 0, options_.model.zoom_max, options_.accel_factor, options_.settle_s)) {}

void ViscaCameraCore::SetPose(int32_t pan, int32_t tilt, uint16_t zoom) {
  pan_.set_position(pan);
  tilt_.set_position(tilt);
  zoom_.set_position(zoom);
}

bool ViscaCameraCore::Busy() const {
  return pan_.moving() || tilt_.moving() || zoom_.moving() || busy_sockets() > 0;
}

int ViscaCameraCore::busy_sockets() const { return (sockets_[1].busy ? 1 : 0) + (sockets_[2].busy ? 1 : 0); }

void ViscaCameraCore::Send(const Emit& emit, Packet p, int delay_ms, uint32_t tag) {
  if (faults.network_change_next > 0) {
    --faults.network_change_next;
    emit(visca::EncodeNetworkChange(options_.address), delay_ms, tag);
  }
  if (faults.reply_sender != 0 && !p.empty() && p[0] != 0x88) p[0] = static_cast<uint8_t>((faults.reply_sender + 8) << 4);
  emit(std::move(p), delay_ms, tag);
}

void ViscaCameraCore::Complete(int y, const Emit& emit) {
  Socket& s = sockets_[y];
  s.busy = false;
  s.kind = Kind::kNone;
  if (faults.missing_completions > 0) {
    --faults.missing_completions;
    return;
  }
  // Never ahead of the command's ACK (scheduled ack_delay_ms after it arrived).
  Send(emit, visca::EncodeCompletion(options_.address, y), options_.ack_delay_ms + 1 + faults.late_completion_ms, s.tag);
}

void ViscaCameraCore::Tick(double dt_s, const Emit& emit) {
  pan_.Advance(dt_s);
  tilt_.Advance(dt_s);
  zoom_.Advance(dt_s);
  for (int y = 1; y <= 2; ++y) {
    Socket& s = sockets_[y];
    if (!s.busy) continue;
    if ((s.kind == Kind::kPanTilt && !pan_.moving() && !tilt_.moving()) || (s.kind == Kind::kZoom && !zoom_.moving()))
      Complete(y, emit);
  }
}

void ViscaCameraCore::Handle(const Packet& p, uint32_t tag, const Emit& emit) {
  const int a = options_.address;
  if (p.size() < 3 || p.back() != visca::kTerminator) return;
  if (p == visca::AddressSet()) {
    Send(emit, Packet{0x88, 0x30, static_cast<uint8_t>(a + 1), 0xFF}, options_.ack_delay_ms, tag);
    return;
  }
  if (p == visca::IfClearBroadcast()) {
    sockets_[1] = sockets_[2] = Socket{};
    Send(emit, p, options_.ack_delay_ms, tag);
    return;
  }
  if (p[0] != (0x80 | a)) return;  // for another camera
  if (p.size() > visca::kMaxPacket) {
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kMessageLength), options_.ack_delay_ms, tag);
    return;
  }
  uint8_t t = p[1];
  if ((t & 0xF0) == 0x20 && p.size() == 3) {
    int y = t & 0x0F;
    if (y >= 1 && y <= 2 && sockets_[y].busy) {
      sockets_[y] = Socket{};  // the cancelled command gets no completion
      Send(emit, visca::EncodeError(a, y, ErrorCode::kCancelled), options_.ack_delay_ms, tag);
    } else {
      Send(emit, visca::EncodeError(a, std::clamp(y, 0, 2), ErrorCode::kNoSocket), options_.ack_delay_ms, tag);
    }
    return;
  }
  if (t == 0x09) {
    Inquiry(p, tag, emit);
    return;
  }
  if (t != 0x01) {
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kSyntax), options_.ack_delay_ms, tag);
    return;
  }
  commands_.push_back(p);
  if (p.size() == 5 && p[2] == 0x00 && p[3] == 0x01) {  // IF_Clear: empties the sockets, no ACK
    sockets_[1] = sockets_[2] = Socket{};
    Send(emit, visca::EncodeCompletion(a, 0), options_.ack_delay_ms, tag);
    return;
  }
  if (faults.buffer_full_next > 0) {
    --faults.buffer_full_next;
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kBufferFull), options_.ack_delay_ms, tag);
    return;
  }
  int y = !sockets_[1].busy ? 1 : (!sockets_[2].busy ? 2 : 0);
  if (y == 0) {
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kBufferFull), options_.ack_delay_ms, tag);
    return;
  }
  bool syntax = false;
  // Validate before accepting: a syntax error comes instead of the ACK.
  SimAxis pan_save = pan_, tilt_save = tilt_, zoom_save = zoom_;
  auto kind = Execute(p, &syntax);
  if (syntax) {
    pan_ = pan_save;
    tilt_ = tilt_save;
    zoom_ = zoom_save;
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kSyntax), options_.ack_delay_ms, tag);
    return;
  }
  ++accepted_;
  Send(emit, visca::EncodeAck(a, y), options_.ack_delay_ms, tag);
  if (faults.not_executable_next > 0) {
    --faults.not_executable_next;
    pan_ = pan_save;
    tilt_ = tilt_save;
    zoom_ = zoom_save;
    Send(emit, visca::EncodeError(a, y, ErrorCode::kNotExecutable), options_.ack_delay_ms + 1, tag);
    return;
  }
  sockets_[y] = Socket{true, kind.value_or(Kind::kNone), tag};
  max_busy_ = std::max(max_busy_, busy_sockets());
  if (!kind) {
    sockets_[y].busy = false;
    if (faults.missing_completions > 0) {
      --faults.missing_completions;
      return;
    }
    Send(emit, visca::EncodeCompletion(a, y), options_.ack_delay_ms + 1 + faults.late_completion_ms, tag);
  }
}

std::optional<ViscaCameraCore::Kind> ViscaCameraCore::Execute(const Packet& p, bool* syntax) {
  const auto& m = options_.model;
  const size_t n = p.size();
  auto bad = [&] {
    *syntax = true;
    return std::nullopt;
  };
  uint8_t cat = n > 2 ? p[2] : 0, op = n > 3 ? p[3] : 0;
  if (cat == 0x06) {
    if (op == 0x01 && n == 9) {
      uint8_t vv = p[4], ww = p[5], dir_p = p[6], dir_t = p[7];
      if (options_.reject_zero_speed && (vv == 0 || ww == 0)) return bad();
      if (vv > m.max_pan_speed || ww > m.max_tilt_speed || dir_p < 1 || dir_p > 3 || dir_t < 1 || dir_t > 3) return bad();
      double fp = vv / static_cast<double>(m.max_pan_speed), ft = ww / static_cast<double>(m.max_tilt_speed);
      // Drive "right" is physically right: counts grow to the right only where pan_sign is +1.
      pan_.SetVelocity(dir_p == 3 ? 0.0 : (dir_p == 2 ? fp : -fp) * m.pan_sign);
      tilt_.SetVelocity(dir_t == 3 ? 0.0 : (dir_t == 1 ? ft : -ft) * m.tilt_sign);
      return std::nullopt;
    }
    if ((op == 0x02 || op == 0x03) && n == static_cast<size_t>(7 + m.layout.pan_nibbles + m.layout.tilt_nibbles)) {
      uint8_t vv = p[4], ww = p[5];
      if (options_.reject_zero_speed && (vv == 0 || (!m.layout.single_speed && ww == 0))) return bad();
      if (vv > m.max_pan_speed || (!m.layout.single_speed && ww > m.max_tilt_speed)) return bad();
      for (size_t i = 6; i + 1 < n; ++i)
        if (p[i] > 0x0F) return bad();
      std::span<const uint8_t> d(p.data() + 6, n - 7);
      int32_t pan = visca::DecodeNibbles(d.subspan(0, m.layout.pan_nibbles), true);
      int32_t tilt = visca::DecodeNibbles(d.subspan(m.layout.pan_nibbles, m.layout.tilt_nibbles), true);
      double fp = vv / static_cast<double>(m.max_pan_speed);
      double ft = m.layout.single_speed ? fp : ww / static_cast<double>(m.max_tilt_speed);
      if (op == 0x03) {
        pan += pan_counts();
        tilt += tilt_counts();
      }
      pan_.SetTarget(pan, fp);
      tilt_.SetTarget(tilt, ft);
      return Kind::kPanTilt;
    }
    if ((op == 0x04 || op == 0x05) && n == 5) {
      pan_.SetTarget(0);
      tilt_.SetTarget(0);
      return Kind::kPanTilt;
    }
    if (op == 0x07 && n == 15) return std::nullopt;  // limit set / clear: accepted
    return bad();
  }
  if (cat == 0x04) {
    if (op == 0x07 && n == 6) {
      uint8_t v = p[4];
      if (v == 0x00) zoom_.SetVelocity(0);
      else if (v == 0x02) zoom_.SetVelocity(0.5);
      else if (v == 0x03) zoom_.SetVelocity(-0.5);
      else if ((v & 0xF0) == 0x20 && (v & 0x0F) <= 7) zoom_.SetVelocity(((v & 0x0F) + 1) / 8.0);
      else if ((v & 0xF0) == 0x30 && (v & 0x0F) <= 7) zoom_.SetVelocity(-((v & 0x0F) + 1) / 8.0);
      else return bad();
      return std::nullopt;
    }
    if (op == 0x47 && n == 9) {
      for (size_t i = 4; i < 8; ++i)
        if (p[i] > 0x0F) return bad();
      int32_t z = visca::DecodeNibbles(std::span<const uint8_t>(p.data() + 4, 4), false);
      if (z > m.zoom_max) return bad();
      zoom_.SetTarget(z);
      return Kind::kZoom;
    }
    if ((op == 0x08 && n == 6) || (op == 0x48 && n == 9) || (op == 0x38 && n == 6) || (op == 0x18 && n == 6) ||
        (op == 0x00 && n == 6))
      return std::nullopt;
    if (op == 0x3F && n == 7 && p[4] <= 2 && p[5] <= 0x0F) {
      if (p[4] == 1) memory_[p[5]] = {pan_.position(), tilt_.position(), zoom_.position()};
      if (p[4] == 0) memory_.erase(p[5]);
      if (p[4] == 2) {
        auto it = memory_.find(p[5]);
        if (it == memory_.end()) return std::nullopt;
        pan_.SetTarget(it->second[0]);
        tilt_.SetTarget(it->second[1]);
        zoom_.SetTarget(it->second[2]);
        return Kind::kPanTilt;
      }
      return std::nullopt;
    }
  }
  return bad();
}

void ViscaCameraCore::Inquiry(const Packet& p, uint32_t tag, const Emit& emit) {
  const int a = options_.address;
  const auto& m = options_.model;
  Packet data;
  bool ok = true;
  if (p.size() == 5 && p[2] == 0x00 && p[3] == 0x02) {
    data = {0x00, 0x20, static_cast<uint8_t>(options_.model_code >> 8), static_cast<uint8_t>(options_.model_code), 0x01,
            0x00, 0x02};
  } else if (p.size() == 5 && p[2] == 0x04 && p[3] == 0x47) {
    visca::AppendNibbles(data, zoom_raw(), 4);
  } else if (p.size() == 5 && p[2] == 0x06 && p[3] == 0x12) {
    Send(emit, visca::EncodePanTiltPosition(a, pan_counts(), tilt_counts(), m.layout), options_.ack_delay_ms, tag);
    return;
  } else if (p.size() == 5 && p[2] == 0x06 && p[3] == 0x11) {
    data = {m.max_pan_speed, m.max_tilt_speed};
  } else if (p.size() == 5 && p[2] == 0x06 && p[3] == 0x10) {
    data = {0x00, static_cast<uint8_t>(pan_.moving() || tilt_.moving() ? 0x04 : 0x00)};
  } else if (p.size() == 5 && p[2] == 0x04 && (p[3] == 0x38 || p[3] == 0x00)) {
    data = {0x02};
  } else {
    ok = false;
  }
  if (!ok) {
    Send(emit, visca::EncodeError(a, 0, ErrorCode::kSyntax), options_.ack_delay_ms, tag);
    return;
  }
  Send(emit, visca::EncodeCompletion(a, 0, data), options_.ack_delay_ms, tag);
}

// ---- on a pty ----

SimViscaCamera::SimViscaCamera(SimViscaOptions options) : SimDevice(options.link_path), core_(std::move(options)) {
  emit_ = [this](Packet p, int delay_ms, uint32_t) { Reply(std::move(p), delay_ms); };
}

SimViscaCamera::~SimViscaCamera() { Shutdown(); }

int32_t SimViscaCamera::pan_counts() const { std::lock_guard l(mutex_); return core_.pan_counts(); }
int32_t SimViscaCamera::tilt_counts() const { std::lock_guard l(mutex_); return core_.tilt_counts(); }
uint16_t SimViscaCamera::zoom_raw() const { std::lock_guard l(mutex_); return core_.zoom_raw(); }
double SimViscaCamera::pan_deg() const { std::lock_guard l(mutex_); return core_.pan_deg(); }
double SimViscaCamera::tilt_deg() const { std::lock_guard l(mutex_); return core_.tilt_deg(); }
int SimViscaCamera::max_busy_sockets() const { std::lock_guard l(mutex_); return core_.max_busy_sockets(); }
std::vector<Packet> SimViscaCamera::commands() const { std::lock_guard l(mutex_); return core_.commands(); }
void SimViscaCamera::SetPose(int32_t pan, int32_t tilt, uint16_t zoom) { std::lock_guard l(mutex_); core_.SetPose(pan, tilt, zoom); }
void SimViscaCamera::SetFaults(const ViscaFaults& f) { std::lock_guard l(mutex_); core_.faults = f; }

bool SimViscaCamera::Busy() const { return core_.Busy(); }

void SimViscaCamera::OnBytes(std::span<const uint8_t> bytes) {
  framer_.Feed(bytes);
  while (auto p = framer_.Next()) {
    RecordReceived(p->bytes);
    core_.Handle(p->bytes, 0, emit_);
  }
}

void SimViscaCamera::OnTick(double dt_s) { core_.Tick(dt_s, emit_); }

// ---- behind UDP ----

SimViscaIpCamera::SimViscaIpCamera(SimViscaOptions options) : core_(std::move(options)) {}

SimViscaIpCamera::~SimViscaIpCamera() { Shutdown(); }

Result<void> SimViscaIpCamera::Start() {
  int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return MakeError(Errc::kIo, "socket", errno);
  fd_.reset(fd);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return MakeError(Errc::kIo, "bind", errno);
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  int efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (efd < 0) return MakeError(Errc::kIo, "eventfd", errno);
  wake_fd_.reset(efd);
  quit_ = false;
  thread_ = std::thread([this] { Loop(); });
  return {};
}

void SimViscaIpCamera::Shutdown() {
  {
    std::lock_guard l(mutex_);
    quit_ = true;
  }
  if (wake_fd_.valid()) {
    uint64_t one = 1;
    ssize_t r = ::write(wake_fd_.get(), &one, sizeof one);
    (void)r;
  }
  if (thread_.joinable()) thread_.join();
}

int32_t SimViscaIpCamera::pan_counts() const { std::lock_guard l(mutex_); return core_.pan_counts(); }
int32_t SimViscaIpCamera::tilt_counts() const { std::lock_guard l(mutex_); return core_.tilt_counts(); }
uint16_t SimViscaIpCamera::zoom_raw() const { std::lock_guard l(mutex_); return core_.zoom_raw(); }
void SimViscaIpCamera::SetFaults(const ViscaFaults& f) { std::lock_guard l(mutex_); core_.faults = f; }
void SimViscaIpCamera::DropNextDatagrams(int n) { std::lock_guard l(mutex_); drop_next_ = n; }
int SimViscaIpCamera::executed_sequences() const { std::lock_guard l(mutex_); return executed_; }
int SimViscaIpCamera::duplicates() const { std::lock_guard l(mutex_); return duplicates_; }

void SimViscaIpCamera::Loop() {
  std::unique_lock lock(mutex_);
  auto last = SimClock::now();
  uint8_t buf[1500];
  auto emit = [this](Packet p, int delay_ms, uint32_t tag) {
    visca::IpPacket ip{visca::IpType::kReply, tag, std::move(p)};
    auto d = visca::EncodeIp(ip);
    if (!d) return;
    if (tag == last_sequence_.value_or(~0u)) last_replies_.push_back(*d);
    outbox_.emplace(SimClock::now() + std::chrono::milliseconds(delay_ms), std::move(*d));
  };
  while (!quit_) {
    auto now = SimClock::now();
    int timeout_ms = core_.Busy() ? 2 : 20;
    if (!outbox_.empty()) {
      auto until = std::chrono::duration_cast<std::chrono::milliseconds>(outbox_.begin()->first - now).count();
      timeout_ms = static_cast<int>(std::clamp<long long>(until, 0, timeout_ms));
    }
    pollfd fds[2] = {{wake_fd_.get(), POLLIN, 0}, {fd_.get(), POLLIN, 0}};
    lock.unlock();
    int r = ::poll(fds, 2, timeout_ms);
    lock.lock();
    if (quit_) break;
    if (r > 0 && (fds[0].revents & POLLIN)) {
      uint64_t v;
      ssize_t n = ::read(wake_fd_.get(), &v, sizeof v);
      (void)n;
    }
    if (r > 0 && (fds[1].revents & POLLIN)) {
      sockaddr_storage from{};
      socklen_t flen = sizeof from;
      ssize_t n = ::recvfrom(fd_.get(), buf, sizeof buf, 0, reinterpret_cast<sockaddr*>(&from), &flen);
      if (n > 0) {
        peer_.assign(reinterpret_cast<uint8_t*>(&from), reinterpret_cast<uint8_t*>(&from) + flen);
        have_peer_ = true;
        auto ip = visca::DecodeIp(std::span<const uint8_t>(buf, static_cast<size_t>(n)));
        if (drop_next_ > 0) {
          --drop_next_;
        } else if (!ip) {
          auto d = visca::EncodeIp(visca::IpPacket{visca::IpType::kControlReply, 0, {0x0F, 0x02}});
          outbox_.emplace(SimClock::now(), *d);
        } else if (ip->type == visca::IpType::kControl) {
          last_sequence_.reset();
          auto d = visca::EncodeIp(visca::IpPacket{visca::IpType::kControlReply, ip->sequence, {0x01}});
          outbox_.emplace(SimClock::now(), *d);
        } else if (last_sequence_ && ip->sequence == *last_sequence_) {
          // A retransmission: answer again with what was sent, do not execute twice.
          ++duplicates_;
          for (const auto& d : last_replies_) outbox_.emplace(SimClock::now(), d);
        } else {
          ++executed_;
          last_sequence_ = ip->sequence;
          last_replies_.clear();
          core_.Handle(ip->payload, ip->sequence, emit);
        }
      }
    }
    now = SimClock::now();
    core_.Tick(std::chrono::duration<double>(now - last).count(), emit);
    last = now;
    while (!outbox_.empty() && outbox_.begin()->first <= now && have_peer_) {
      auto& d = outbox_.begin()->second;
      ::sendto(fd_.get(), d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(peer_.data()),
               static_cast<socklen_t>(peer_.size()));
      outbox_.erase(outbox_.begin());
    }
  }
}

}  // namespace ptzcal::drivers::sim
