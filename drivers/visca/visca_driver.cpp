#include "drivers/visca/visca_driver.h"

#include <algorithm>
#include <cmath>
#include <thread>

namespace ptzcal::drivers {
namespace {

using visca::ErrorCode;
using visca::Packet;
using visca::Reply;
using visca::ReplyKind;

bool Finite(std::optional<double> v) { return !v || std::isfinite(*v); }

Error FromViscaError(const std::string& what, ErrorCode code) {
  Errc c = code == ErrorCode::kBufferFull ? Errc::kBusy : Errc::kDeviceError;
  return Error{c, 0, what + ": camera answered " + visca::ToString(code)};
}

}  // namespace

ViscaDriver::ViscaDriver(std::unique_ptr<visca::ViscaTransport> transport, ViscaOptions options)
    : transport_(std::move(transport)), options_(std::move(options)) {}

ViscaDriver::~ViscaDriver() { Close(); }

std::string ViscaDriver::Name() const {
  return std::string(transport_->is_ip() ? "visca-ip[" : "visca[") + transport_->Name() + "#" +
         std::to_string(options_.address) + "]";
}

Result<void> ViscaDriver::Open() {
  if (opened_) return {};
  if (options_.address < 1 || options_.address > 7) return MakeError(Errc::kInvalidArgument, "VISCA address must be 1..7");
  if (options_.model.pan_counts_per_deg <= 0 || options_.model.tilt_counts_per_deg <= 0)
    return MakeError(Errc::kInvalidArgument, "VISCA model without units (choose a model)");
  if (options_.ack_timeout_ms < 1 || options_.inquiry_timeout_ms < 1 || options_.completion_timeout_ms < 1)
    return MakeError(Errc::kInvalidArgument, "VISCA timeouts must be positive");
  if (auto r = transport_->Open(); !r) return r;
  opened_ = true;
  need_init_ = true;
  pending_.clear();
  failed_.clear();
  if (auto r = Init(); !r) {
    Close();
    return r;
  }
  return {};
}

void ViscaDriver::Close() {
  transport_->Close();
  opened_ = false;
  pending_.clear();
}

bool ViscaDriver::IsOpen() const { return opened_; }

PtzCapabilities ViscaDriver::Capabilities() const {
  const auto& m = options_.model;
  PtzCapabilities c;
  c.has_zoom = true;
  c.pan_deg = {m.PanMinDeg(), m.PanMaxDeg()};
  c.tilt_deg = {m.TiltMinDeg(), m.TiltMaxDeg()};
  c.zoom_raw = {0.0, static_cast<double>(m.zoom_max)};
  c.max_pan_speed_dps = m.max_pan_dps;
  c.max_tilt_speed_dps = m.max_tilt_dps;
  c.pan_step_deg = 1.0 / m.pan_counts_per_deg;
  c.tilt_step_deg = 1.0 / m.tilt_counts_per_deg;
  return c;
}

Result<void> ViscaDriver::Init() {
  if (transport_->is_ip()) {
    // Over IP addresses are locked and the transport's RESET has synchronised the sequence.
    need_init_ = false;
    ++inits_;
    return {};
  }
  transport_->DropInput();
  if (auto r = transport_->Send(visca::AddressSet()); !r) return r;
  auto deadline = clock().After(options_.ack_timeout_ms);
  for (;;) {
    auto p = transport_->Receive(deadline);
    if (!p) {
      if (p.error().code == Errc::kTimeout)
        return MakeError(Errc::kTimeout, Name() + ": no camera answered address set (88 30 01 FF)");
      return std::unexpected(p.error());
    }
    auto r = visca::ParseReply(*p);
    if (r && r->kind == ReplyKind::kAddressSet) break;
  }
  if (auto r = transport_->Send(visca::IfClearBroadcast()); !r) return r;
  deadline = clock().After(options_.ack_timeout_ms);
  for (;;) {
    auto p = transport_->Receive(deadline);
    if (!p) {
      if (p.error().code == Errc::kTimeout) break;  // not every camera returns the broadcast: go on
      return std::unexpected(p.error());
    }
    auto r = visca::ParseReply(*p);
    if (r && r->kind == ReplyKind::kIfClearBroadcast) break;
  }
  pending_.clear();  // IF_Clear empties both sockets
  need_init_ = false;
  ++inits_;
  return {};
}

Result<void> ViscaDriver::Ready() {
  if (!opened_) return MakeError(Errc::kNotOpen, Name() + " is not open");
  auto reopened = transport_->EnsureOpen(clock().After(options_.reconnect_wait_ms));
  if (!reopened) return std::unexpected(reopened.error());
  if (*reopened) {
    pending_.clear();
    need_init_ = true;
  }
  if (need_init_) return Init();
  return {};
}

void ViscaDriver::Dispatch(const Reply& r) {
  auto by_socket = [&](int socket) {
    return std::find_if(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.socket == socket; });
  };
  switch (r.kind) {
    case ReplyKind::kAck: {
      auto it = by_socket(0);
      if (it != pending_.end()) it->socket = r.socket;
      break;
    }
    case ReplyKind::kCompletion:
      if (r.socket != 0) {
        auto it = by_socket(r.socket);  // FIFO per socket: the oldest command in that socket
        if (it != pending_.end()) pending_.erase(it);
        else ++unmatched_completions_;
      }
      break;
    case ReplyKind::kError:
      if (r.socket != 0) {
        auto it = by_socket(r.socket);
        if (it != pending_.end()) {
          failed_.emplace_back(it->id, FromViscaError(it->what, r.error));
          pending_.erase(it);
        }
      }
      break;
    case ReplyKind::kNetworkChange:
      if (!transport_->is_ip()) need_init_ = true;
      break;
    default:
      break;
  }
}

Result<Reply> ViscaDriver::ReceiveOne(TimePoint deadline) {
  for (;;) {
    auto p = transport_->Receive(deadline);
    if (!p) {
      if (p.error().code == Errc::kDeviceGone) {
        pending_.clear();
        need_init_ = true;
      }
      return std::unexpected(p.error());
    }
    auto r = visca::ParseReply(*p);
    if (!r) continue;  // not a reply (garbage that framed, an echo of a command): skip
    if (!options_.accept_any_sender && r->sender != 0 && r->sender != options_.address) continue;
    return *r;
  }
}

Result<void> ViscaDriver::MakeRoom(TimePoint deadline) {
  while (pending_.size() >= 2) {
    auto r = ReceiveOne(deadline);
    if (!r) {
      if (r.error().code == Errc::kTimeout)
        return MakeError(Errc::kBusy, Name() + ": both sockets still busy (" + pending_[0].what + ", " + pending_[1].what + ")");
      return std::unexpected(r.error());
    }
    Dispatch(*r);
  }
  return {};
}

Result<int> ViscaDriver::Command(const Packet& packet, const std::string& what) {
  if (auto r = Ready(); !r) return std::unexpected(r.error());
  if (auto r = MakeRoom(clock().After(options_.completion_timeout_ms)); !r) return std::unexpected(r.error());
  int id = next_id_++;
  pending_.push_back({id, 0, what, clock().Now()});
  auto forget = [&] {
    pending_.erase(std::remove_if(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.id == id; }),
                   pending_.end());
  };
  if (auto r = transport_->Send(packet); !r) {
    forget();
    return std::unexpected(r.error());
  }
  int retransmits = 0;
  bool resent_after_full = false;
  auto deadline = clock().After(options_.ack_timeout_ms);
  for (;;) {
    auto r = ReceiveOne(deadline);
    if (!r) {
      if (r.error().code == Errc::kTimeout && transport_->is_ip() && retransmits < options_.ip_retransmits) {
        ++retransmits;
        if (auto t = transport_->Retransmit(); !t) {
          forget();
          return std::unexpected(t.error());
        }
        deadline = clock().After(options_.ack_timeout_ms);
        continue;
      }
      forget();
      if (r.error().code == Errc::kTimeout)
        return MakeError(Errc::kTimeout, Name() + ": no ACK for " + what + " within " + std::to_string(options_.ack_timeout_ms) + " ms");
      return std::unexpected(r.error());
    }
    bool ours_waiting = std::any_of(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.id == id && p.socket == 0; });
    bool error_for_socket = r->kind == ReplyKind::kError && r->socket != 0 &&
                            std::any_of(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.socket == r->socket; });
    if (r->kind == ReplyKind::kError && !error_for_socket && ours_waiting) {
      if (r->error == ErrorCode::kBufferFull && !resent_after_full) {
        // Not accepted. Wait for a socket to free, then resend once.
        resent_after_full = true;
        auto wait_deadline = clock().After(options_.completion_timeout_ms);
        size_t others = pending_.size() - 1;
        while (others > 0 && pending_.size() - 1 >= others) {
          auto w = ReceiveOne(wait_deadline);
          if (!w) break;
          Dispatch(*w);
        }
        if (auto s = transport_->Send(packet); !s) {
          forget();
          return std::unexpected(s.error());
        }
        deadline = clock().After(options_.ack_timeout_ms);
        continue;
      }
      forget();
      return std::unexpected(FromViscaError(what, r->error));
    }
    if (r->kind == ReplyKind::kCompletion && r->socket == 0 && r->data.empty() && ours_waiting) {
      forget();  // a device-setting command (or a socketless camera): completed without ACK
      return id;
    }
    Dispatch(*r);
    auto it = std::find_if(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.id == id; });
    if (it == pending_.end()) {
      if (auto f = FailIfErrored(id); !f) return std::unexpected(f.error());
      return id;
    }
    if (it->socket != 0) return id;
  }
}

Result<void> ViscaDriver::FailIfErrored(int id) {
  auto it = std::find_if(failed_.begin(), failed_.end(), [&](const auto& f) { return f.first == id; });
  if (it == failed_.end()) return {};
  Error e = it->second;
  failed_.erase(it);
  return std::unexpected(e);
}

Result<void> ViscaDriver::WaitCompleted(int id, TimePoint deadline) {
  auto has = [&] { return std::any_of(pending_.begin(), pending_.end(), [&](const Pending& p) { return p.id == id; }); };
  while (has()) {
    auto r = ReceiveOne(deadline);
    if (!r) {
      if (r.error().code == Errc::kTimeout) return MakeError(Errc::kTimeout, Name() + ": no completion in time");
      return std::unexpected(r.error());
    }
    Dispatch(*r);
  }
  return FailIfErrored(id);
}

Result<Reply> ViscaDriver::Inquire(const Packet& packet) {
  if (auto r = Ready(); !r) return std::unexpected(r.error());
  if (auto r = transport_->Send(packet); !r) return std::unexpected(r.error());
  int retransmits = 0;
  auto deadline = clock().After(options_.inquiry_timeout_ms);
  for (;;) {
    auto r = ReceiveOne(deadline);
    if (!r) {
      int allowed = transport_->is_ip() ? options_.ip_retransmits : options_.inquiry_retries;
      if (r.error().code == Errc::kTimeout && retransmits < allowed) {
        ++retransmits;
        if (auto t = transport_->Retransmit(); !t) return std::unexpected(t.error());
        deadline = clock().After(options_.inquiry_timeout_ms);
        continue;
      }
      if (r.error().code == Errc::kTimeout)
        return MakeError(Errc::kTimeout, Name() + ": no answer to inquiry within " + std::to_string(options_.inquiry_timeout_ms) + " ms");
      return std::unexpected(r.error());
    }
    if (r->kind == ReplyKind::kCompletion && r->socket == 0 && !r->data.empty()) return *r;
    if (r->kind == ReplyKind::kError && r->socket == 0) return std::unexpected(FromViscaError("inquiry", r->error));
    Dispatch(*r);  // ACKs/completions of commands in flight; an ACK for an inquiry is ignored
  }
}

uint8_t ViscaDriver::PanSpeed(double f) const {
  long c = std::lround(std::fabs(f) * options_.model.max_pan_speed);
  return static_cast<uint8_t>(std::clamp<long>(c, 1, options_.model.max_pan_speed));
}
uint8_t ViscaDriver::TiltSpeed(double f) const {
  long c = std::lround(std::fabs(f) * options_.model.max_tilt_speed);
  return static_cast<uint8_t>(std::clamp<long>(c, 1, options_.model.max_tilt_speed));
}

Result<void> ViscaDriver::MoveAbsolute(const AbsoluteMove& move) {
  if (!Finite(move.pan_deg) || !Finite(move.tilt_deg) || !Finite(move.zoom) || !Finite(move.zoom_raw) ||
      !std::isfinite(move.speed) || move.speed <= 0 || move.speed > 1)
    return MakeError(Errc::kInvalidArgument, "absolute move with a non-finite value or a speed outside (0, 1]");
  const auto& m = options_.model;
  if (move.pan_deg && (*move.pan_deg < m.PanMinDeg() - 1e-9 || *move.pan_deg > m.PanMaxDeg() + 1e-9))
    return MakeError(Errc::kInvalidArgument, "pan outside the " + m.name + " range");
  if (move.tilt_deg && (*move.tilt_deg < m.TiltMinDeg() - 1e-9 || *move.tilt_deg > m.TiltMaxDeg() + 1e-9))
    return MakeError(Errc::kInvalidArgument, "tilt outside the " + m.name + " range");
  std::optional<uint16_t> zoom;
  if (move.zoom_raw) {
    if (*move.zoom_raw < 0 || *move.zoom_raw > m.zoom_max) return MakeError(Errc::kInvalidArgument, "raw zoom outside range");
    zoom = static_cast<uint16_t>(std::lround(*move.zoom_raw));
  } else if (move.zoom) {
    if (*move.zoom < 0 || *move.zoom > 1) return MakeError(Errc::kInvalidArgument, "zoom must be in [0, 1]");
    zoom = static_cast<uint16_t>(std::lround(*move.zoom * m.zoom_tele));
  }
  continuous_ = false;
  if (move.pan_deg || move.tilt_deg) {
    int32_t pan = 0, tilt = 0;
    if (!move.pan_deg || !move.tilt_deg) {
      // One packet sets both axes: keep the other where it is.
      auto inq = visca::PanTiltPositionInquiry(options_.address);
      auto r = Inquire(*inq);
      if (!r) return std::unexpected(r.error());
      auto pos = visca::DecodePanTiltPosition(*r);
      if (!pos) return std::unexpected(pos.error());
      pan = pos->pan;
      tilt = pos->tilt;
    }
    if (move.pan_deg) pan = std::clamp(m.PanCounts(*move.pan_deg), std::min(m.pan_min, m.pan_max), std::max(m.pan_min, m.pan_max));
    if (move.tilt_deg) tilt = std::clamp(m.TiltCounts(*move.tilt_deg), std::min(m.tilt_min, m.tilt_max), std::max(m.tilt_min, m.tilt_max));
    auto pkt = visca::PanTiltAbsolute(options_.address, PanSpeed(move.speed), TiltSpeed(move.speed), pan, tilt, m.layout);
    if (!pkt) return std::unexpected(pkt.error());
    if (auto r = Command(*pkt, "pan-tilt absolute"); !r) return std::unexpected(r.error());
  }
  if (zoom) {
    auto pkt = visca::ZoomDirect(options_.address, *zoom);
    if (!pkt) return std::unexpected(pkt.error());
    if (auto r = Command(*pkt, "zoom direct"); !r) return std::unexpected(r.error());
  }
  return {};
}

Result<void> ViscaDriver::MoveRelative(const RelativeMove& move) {
  if (!std::isfinite(move.pan_deg) || !std::isfinite(move.tilt_deg) || !std::isfinite(move.zoom) ||
      !std::isfinite(move.speed) || move.speed <= 0 || move.speed > 1)
    return MakeError(Errc::kInvalidArgument, "relative move with a non-finite value or a speed outside (0, 1]");
  const auto& m = options_.model;
  continuous_ = false;
  if (move.pan_deg != 0 || move.tilt_deg != 0) {
    auto pkt = visca::PanTiltRelative(options_.address, PanSpeed(move.speed), TiltSpeed(move.speed), m.PanCounts(move.pan_deg),
                                      m.TiltCounts(move.tilt_deg), m.layout);
    if (!pkt) return std::unexpected(pkt.error());
    if (auto r = Command(*pkt, "pan-tilt relative"); !r) return std::unexpected(r.error());
  }
  if (move.zoom != 0) {
    auto inq = visca::ZoomPositionInquiry(options_.address);
    auto r = Inquire(*inq);
    if (!r) return std::unexpected(r.error());
    auto z = visca::DecodeZoomPosition(*r);
    if (!z) return std::unexpected(z.error());
    double target = std::clamp(*z + move.zoom * m.zoom_tele, 0.0, static_cast<double>(m.zoom_tele));
    auto pkt = visca::ZoomDirect(options_.address, static_cast<uint16_t>(std::lround(target)));
    if (auto c = Command(*pkt, "zoom direct"); !c) return std::unexpected(c.error());
  }
  return {};
}

Result<void> ViscaDriver::MoveContinuous(const ContinuousMove& move) {
  for (double s : {move.pan_speed, move.tilt_speed, move.zoom_speed})
    if (!std::isfinite(s) || s < -1.0 || s > 1.0) return MakeError(Errc::kInvalidArgument, "continuous speeds must be in [-1, 1]");
  if (move.pan_speed == 0 && move.tilt_speed == 0 && move.zoom_speed == 0) return Stop();
  visca::PanDir pan = move.pan_speed > 0 ? visca::PanDir::kRight : (move.pan_speed < 0 ? visca::PanDir::kLeft : visca::PanDir::kStop);
  visca::TiltDir tilt = move.tilt_speed > 0 ? visca::TiltDir::kUp : (move.tilt_speed < 0 ? visca::TiltDir::kDown : visca::TiltDir::kStop);
  // The held axis still gets a non-zero speed byte: a zero is a syntax error on Sony.
  auto pkt = visca::PanTiltDrive(options_.address, PanSpeed(move.pan_speed), TiltSpeed(move.tilt_speed), pan, tilt);
  if (!pkt) return std::unexpected(pkt.error());
  if (auto r = Command(*pkt, "pan-tilt drive"); !r) return std::unexpected(r.error());
  if (move.zoom_speed != 0) {
    int p = static_cast<int>(std::clamp<long>(std::lround(std::fabs(move.zoom_speed) * 7), 0, 7));
    auto z = move.zoom_speed > 0 ? visca::ZoomTele(options_.address, p) : visca::ZoomWide(options_.address, p);
    if (auto r = Command(*z, "zoom drive"); !r) return std::unexpected(r.error());
  }
  continuous_ = true;
  return {};
}

Result<void> ViscaDriver::Stop() {
  if (auto r = Ready(); !r) return r;
  // Stop must not wait behind two busy sockets: cancel the older command.
  if (pending_.size() >= 2 && pending_[0].socket != 0) {
    auto c = visca::Cancel(options_.address, pending_[0].socket);
    if (auto s = transport_->Send(*c); !s) return s;
    auto deadline = clock().After(options_.ack_timeout_ms);
    size_t before = pending_.size();
    while (pending_.size() >= before) {
      auto r = ReceiveOne(deadline);
      if (!r) break;
      Dispatch(*r);
    }
  }
  const auto& m = options_.model;
  auto pkt = visca::PanTiltStop(options_.address, m.max_pan_speed, m.max_tilt_speed);
  auto id = Command(*pkt, "pan-tilt stop");
  if (!id) return std::unexpected(id.error());
  auto z = visca::ZoomStop(options_.address);
  if (auto r = Command(*z, "zoom stop"); !r) return std::unexpected(r.error());
  continuous_ = true;  // the head decelerates: WaitIdle observes it
  return {};
}

Result<void> ViscaDriver::Home() {
  continuous_ = false;
  auto pkt = visca::PanTiltHome(options_.address);
  if (auto r = Command(*pkt, "home"); !r) return std::unexpected(r.error());
  return {};
}

Result<void> ViscaDriver::RecallPreset(int preset) {
  auto pkt = visca::MemoryRecall(options_.address, preset);
  if (!pkt) return std::unexpected(pkt.error());
  continuous_ = false;
  if (auto r = Command(*pkt, "preset recall"); !r) return std::unexpected(r.error());
  return {};
}

Result<void> ViscaDriver::StorePreset(int preset) {
  auto pkt = visca::MemorySet(options_.address, preset);
  if (!pkt) return std::unexpected(pkt.error());
  auto id = Command(*pkt, "preset set");
  if (!id) return std::unexpected(id.error());
  return WaitCompleted(*id, clock().After(options_.completion_timeout_ms));
}

Result<PtzPosition> ViscaDriver::Position() {
  const auto& m = options_.model;
  auto r = Inquire(*visca::PanTiltPositionInquiry(options_.address));
  if (!r) return std::unexpected(r.error());
  auto pt = visca::DecodePanTiltPosition(*r);
  if (!pt) return std::unexpected(pt.error());
  auto zr = Inquire(*visca::ZoomPositionInquiry(options_.address));
  if (!zr) return std::unexpected(zr.error());
  auto z = visca::DecodeZoomPosition(*zr);
  if (!z) return std::unexpected(z.error());
  PtzPosition p;
  p.pan_deg = m.PanDeg(pt->pan);
  p.tilt_deg = m.TiltDeg(pt->tilt);
  p.zoom_raw = *z;
  p.zoom = std::min(1.0, *z / static_cast<double>(m.zoom_tele));
  p.moving = !pending_.empty();
  return p;
}

Result<void> ViscaDriver::WaitIdle(int timeout_ms) {
  if (timeout_ms < 0) return MakeError(Errc::kInvalidArgument, "negative timeout");
  if (auto r = Ready(); !r) return r;
  const auto caller_deadline = clock().After(timeout_ms);
  while (!pending_.empty()) {
    // Wait no longer than the caller allows, nor past the point where the oldest command's
    // completion counts as lost.
    auto oldest = pending_.front().sent;
    for (const Pending& p : pending_) oldest = std::min(oldest, p.sent);
    const auto deadline = std::min(caller_deadline, oldest + std::chrono::milliseconds(options_.completion_timeout_ms));
    auto r = ReceiveOne(deadline);
    if (!r) {
      if (r.error().code == Errc::kTimeout) {
        std::string what = pending_[0].what;
        // A caller may wait in short slices (the daemon does, so that other requests interleave):
        // a command still within completion_timeout_ms of being sent is only not done yet. Past
        // that, the camera lost track of (or never sends) the completion: forget it and resync
        // (IF_Clear on the next call) rather than let a stale socket entry swallow a later one.
        const auto now = clock().Now();
        const bool stale = std::any_of(pending_.begin(), pending_.end(), [&](const Pending& p) {
          return now - p.sent >= std::chrono::milliseconds(options_.completion_timeout_ms);
        });
        if (stale) {
          pending_.clear();
          need_init_ = true;
        }
        return MakeError(Errc::kTimeout, Name() + ": " + what + " not completed within " + std::to_string(timeout_ms) + " ms");
      }
      return std::unexpected(r.error());
    }
    Dispatch(*r);
  }
  if (!failed_.empty()) {
    Error e = failed_.front().second;
    failed_.clear();
    return std::unexpected(e);
  }
  if (!continuous_) return {};
  const auto deadline = caller_deadline;
  // A drive completes when accepted; the head still moves. Observe it until two readings agree.
  std::optional<PtzPosition> last;
  for (;;) {
    auto p = Position();
    if (!p) return std::unexpected(p.error());
    if (last && p->pan_deg == last->pan_deg && p->tilt_deg == last->tilt_deg && p->zoom_raw == last->zoom_raw) {
      continuous_ = false;
      return {};
    }
    last = *p;
    if (clock().After(options_.idle_poll_ms) > deadline)
      return MakeError(Errc::kTimeout, Name() + " still moving after " + std::to_string(timeout_ms) + " ms");
    clock().SleepForMs(options_.idle_poll_ms);  // the poll period
  }
}

std::unique_ptr<ViscaDriver> MakeSerialViscaDriver(SerialConfig serial, ViscaOptions options) {
  return std::make_unique<ViscaDriver>(std::make_unique<visca::SerialViscaTransport>(std::move(serial)), std::move(options));
}

std::unique_ptr<ViscaDriver> MakeUdpViscaDriver(visca::UdpOptions udp, ViscaOptions options) {
  return std::make_unique<ViscaDriver>(std::make_unique<visca::UdpViscaTransport>(std::move(udp)), std::move(options));
}

}  // namespace ptzcal::drivers
