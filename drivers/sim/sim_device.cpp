#include "drivers/sim/sim_device.h"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace ptzcal::drivers::sim {

SimDevice::SimDevice(std::string link_path) : link_path_(std::move(link_path)) {}

SimDevice::~SimDevice() { Shutdown(); }

Result<void> SimDevice::Start() {
  std::lock_guard lock(mutex_);
  if (thread_.joinable()) return {};
  auto pty = Pty::Create();
  if (!pty) return std::unexpected(pty.error());
  pty_ = std::move(*pty);
  if (!link_path_.empty())
    if (auto r = PointSymlink(link_path_, pty_.slave_path()); !r) return r;
  int efd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (efd < 0) return MakeError(Errc::kIo, "eventfd", errno);
  wake_fd_.reset(efd);
  quit_ = false;
  last_tick_ = SimClock::now();
  thread_ = std::thread([this] { Loop(); });
  return {};
}

void SimDevice::Shutdown() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  Wake();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mutex_);
  pty_.HangUp();
  if (!link_path_.empty()) ::unlink(link_path_.c_str());
}

void SimDevice::Wake() {
  if (wake_fd_.valid()) {
    uint64_t one = 1;
    ssize_t r = ::write(wake_fd_.get(), &one, sizeof one);
    (void)r;
  }
}

std::string SimDevice::device_path() const {
  std::lock_guard lock(mutex_);
  return link_path_.empty() ? pty_.slave_path() : link_path_;
}

std::string SimDevice::slave_path() const {
  std::lock_guard lock(mutex_);
  return pty_.slave_path();
}

void SimDevice::HangUp() {
  {
    std::lock_guard lock(mutex_);
    pty_.HangUp();
    // As udev removes the /dev/serial/by-id link of an unplugged adapter. (Left in place it could
    // point at a new, unrelated pty that reuses the number.)
    if (!link_path_.empty()) ::unlink(link_path_.c_str());
    outbox_.clear();
    write_backlog_.clear();
  }
  Wake();
}

Result<void> SimDevice::Reappear() {
  {
    std::lock_guard lock(mutex_);
    auto pty = Pty::Create();
    if (!pty) return std::unexpected(pty.error());
    pty_ = std::move(*pty);
    if (!link_path_.empty())
      if (auto r = PointSymlink(link_path_, pty_.slave_path()); !r) return r;
  }
  Wake();
  return {};
}

void SimDevice::SetLinkFaults(const LinkFaults& faults) {
  std::lock_guard lock(mutex_);
  faults_ = faults;
}

LinkFaults SimDevice::link_faults() const {
  std::lock_guard lock(mutex_);
  return faults_;
}

void SimDevice::SetRecording(bool on) {
  std::lock_guard lock(mutex_);
  recording_ = on;
}

Transcript SimDevice::TakeTranscript() {
  std::lock_guard lock(mutex_);
  Transcript t = std::move(transcript_);
  transcript_ = {};
  return t;
}

uint64_t SimDevice::bytes_received() const {
  std::lock_guard lock(mutex_);
  return bytes_received_;
}

void SimDevice::RecordReceived(const std::vector<uint8_t>& frame) {
  if (!recording_) return;
  TranscriptLine l;
  l.kind = TranscriptLine::Kind::kSend;
  l.bytes = frame;
  transcript_.lines.push_back(std::move(l));
}

void SimDevice::Reply(std::vector<uint8_t> bytes, int delay_ms) {
  if (faults_.mute_replies > 0) {
    --faults_.mute_replies;
    return;
  }
  delay_ms += faults_.reply_delay_ms;
  if (faults_.garbage_replies > 0) {
    --faults_.garbage_replies;
    bytes.insert(bytes.begin(), faults_.garbage.begin(), faults_.garbage.end());
  }
  if (recording_) {
    if (delay_ms > 0) {
      TranscriptLine d;
      d.kind = TranscriptLine::Kind::kDelay;
      d.delay_ms = delay_ms;
      transcript_.lines.push_back(d);
    }
    TranscriptLine l;
    l.kind = TranscriptLine::Kind::kReceive;
    l.bytes = bytes;
    transcript_.lines.push_back(std::move(l));
  }
  if (faults_.drop_sent_bytes > 0) {
    size_t n = std::min<size_t>(static_cast<size_t>(faults_.drop_sent_bytes), bytes.size());
    faults_.drop_sent_bytes -= static_cast<int>(n);
    bytes.erase(bytes.begin(), bytes.begin() + static_cast<long>(n));
  }
  if (bytes.empty()) return;
  outbox_.emplace(SimClock::now() + std::chrono::milliseconds(delay_ms), std::move(bytes));
}

void SimDevice::FlushDue(SimClock::time_point now) {
  while (!outbox_.empty() && outbox_.begin()->first <= now) {
    auto& b = outbox_.begin()->second;
    write_backlog_.insert(write_backlog_.end(), b.begin(), b.end());
    outbox_.erase(outbox_.begin());
  }
  if (write_backlog_.empty() || !pty_.valid()) return;
  ssize_t w = ::write(pty_.master(), write_backlog_.data(), write_backlog_.size());
  if (w > 0) write_backlog_.erase(write_backlog_.begin(), write_backlog_.begin() + w);
}

void SimDevice::Loop() {
  std::unique_lock lock(mutex_);
  uint8_t buf[512];
  while (!quit_) {
    auto now = SimClock::now();
    // At rest with nothing to send, nothing changes with time: block until a byte or Wake()
    // arrives, so that an idle simulated device (and the daemon it lives in) uses no CPU.
    const bool idle = !Busy() && outbox_.empty() && write_backlog_.empty();
    int timeout_ms = idle ? -1 : Busy() ? 2 : 20;
    if (!outbox_.empty()) {
      auto until = std::chrono::duration_cast<std::chrono::milliseconds>(outbox_.begin()->first - now).count();
      timeout_ms = static_cast<int>(std::clamp<long long>(until, 0, timeout_ms));
    }
    if (!write_backlog_.empty()) timeout_ms = std::min(timeout_ms, 1);
    pollfd fds[2] = {{wake_fd_.get(), POLLIN, 0}, {pty_.valid() ? pty_.master() : -1, POLLIN, 0}};
    lock.unlock();
    int r = ::poll(fds, 2, timeout_ms);
    lock.lock();
    if (quit_) break;
    // The time spent blocked is no motion time: a move commanded now starts from here.
    if (idle) last_tick_ = SimClock::now();
    if (r > 0 && (fds[0].revents & POLLIN)) {
      uint64_t v;
      ssize_t n = ::read(wake_fd_.get(), &v, sizeof v);
      (void)n;
    }
    if (r > 0 && pty_.valid() && fds[1].fd == pty_.master() && (fds[1].revents & POLLIN)) {
      ssize_t n = ::read(pty_.master(), buf, sizeof buf);
      if (n > 0) {
        bytes_received_ += static_cast<uint64_t>(n);
        std::span<const uint8_t> in(buf, static_cast<size_t>(n));
        if (faults_.drop_received_bytes > 0) {
          size_t d = std::min<size_t>(static_cast<size_t>(faults_.drop_received_bytes), in.size());
          faults_.drop_received_bytes -= static_cast<int>(d);
          in = in.subspan(d);
        }
        if (faults_.rs485_echo && !in.empty()) write_backlog_.insert(write_backlog_.end(), in.begin(), in.end());
        if (!in.empty()) OnBytes(in);
      }
    }
    now = SimClock::now();
    double dt = std::chrono::duration<double>(now - last_tick_).count();
    last_tick_ = now;
    OnTick(dt);
    FlushDue(now);
  }
}

}  // namespace ptzcal::drivers::sim
