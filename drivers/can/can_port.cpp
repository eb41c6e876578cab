#include "drivers/can/can_port.h"

#include <fcntl.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <poll.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <thread>

#include "base/log.h"

namespace ptzcal::drivers {
namespace {

// Debug level: every frame on the bus, as candump writes it ("> " sent, "< " received).
PTZCAL_LOG_CATEGORY(kLog, "Can");

bool IsGoneErrno(int err) { return err == ENETDOWN || err == ENODEV || err == ENXIO || err == ENETUNREACH; }

void Append(std::string* s, const char* what) {
  if (!s->empty()) *s += "; ";
  *s += what;
}

}  // namespace

uint32_t DefaultCanErrorMask() {
  return CAN_ERR_TX_TIMEOUT | CAN_ERR_LOSTARB | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX | CAN_ERR_ACK |
         CAN_ERR_BUSOFF | CAN_ERR_RESTARTED;
}

std::optional<CanBusError> DecodeErrorFrame(const can_frame& frame) {
  if ((frame.can_id & CAN_ERR_FLAG) == 0) return std::nullopt;
  CanBusError e;
  e.classes = frame.can_id & CAN_ERR_MASK;
  e.controller = frame.data[1];
  e.protocol = frame.data[2];
  e.transceiver = frame.data[4];
  if (e.classes & CAN_ERR_TX_TIMEOUT) Append(&e.description, "TX timeout");
  if (e.classes & CAN_ERR_LOSTARB) Append(&e.description, "lost arbitration");
  if (e.classes & CAN_ERR_CRTL) {
    std::string c = "controller problem";
    if (e.controller & CAN_ERR_CRTL_RX_OVERFLOW) c += " RX-overflow";
    if (e.controller & CAN_ERR_CRTL_TX_OVERFLOW) c += " TX-overflow";
    if (e.controller & CAN_ERR_CRTL_RX_WARNING) c += " RX-warning";
    if (e.controller & CAN_ERR_CRTL_TX_WARNING) c += " TX-warning";
    if (e.controller & CAN_ERR_CRTL_RX_PASSIVE) c += " RX-passive";
    if (e.controller & CAN_ERR_CRTL_TX_PASSIVE) c += " TX-passive";
    if (e.controller & CAN_ERR_CRTL_ACTIVE) c += " back-to-error-active";
    e.error_passive = (e.controller & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) != 0;
    Append(&e.description, c.c_str());
  }
  if (e.classes & CAN_ERR_PROT) Append(&e.description, "protocol violation");
  if (e.classes & CAN_ERR_TRX) Append(&e.description, "transceiver problem");
  if (e.classes & CAN_ERR_ACK) {
    e.no_ack = true;
    Append(&e.description, "no ACK on transmission (drives unpowered or not connected?)");
  }
  if (e.classes & CAN_ERR_BUSOFF) {
    e.bus_off = true;
    Append(&e.description, "bus-off");
  }
  if (e.classes & CAN_ERR_BUSERROR) Append(&e.description, "bus error");
  if (e.classes & CAN_ERR_RESTARTED) {
    e.restarted = true;
    Append(&e.description, "controller restarted");
  }
  if (e.description.empty()) e.description = "error frame";
  return e;
}

std::string FormatFrame(const can_frame& frame) {
  char buf[64];
  int n = std::snprintf(buf, sizeof(buf), "%03X [%u]", frame.can_id & CAN_SFF_MASK, unsigned{frame.len});
  for (int i = 0; i < frame.len && i < 8 && n < static_cast<int>(sizeof(buf)) - 4; ++i)
    n += std::snprintf(buf + n, sizeof(buf) - n, " %02X", unsigned{frame.data[i]});
  return buf;
}

can_frame MakeFrame(uint32_t id, std::initializer_list<uint8_t> data) {
  can_frame f{};
  f.can_id = id;
  f.len = static_cast<uint8_t>(std::min<size_t>(data.size(), 8));
  std::copy_n(data.begin(), f.len, f.data);
  return f;
}

CanPort::CanPort(CanPortOptions options, CanIo* io, Clock* clock)
    : options_(std::move(options)),
      io_(io != nullptr ? io : &SystemCanIo()),
      clock_(clock != nullptr ? clock : &MonotonicClock()) {}

CanPort::~CanPort() { Close(); }

Result<void> CanPort::Open() {
  if (fd_ >= 0) return {};
  if (options_.filters.size() > CAN_RAW_FILTER_MAX)
    return MakeError(Errc::kInvalidArgument, "more than " + std::to_string(CAN_RAW_FILTER_MAX) + " CAN filters");
  const int fd = io_->Socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    if (-fd == EAFNOSUPPORT)
      return MakeError(Errc::kNotSupported, "this kernel has no SocketCAN (socket(PF_CAN) failed)", -fd);
    return MakeError(Errc::kIo, "cannot create a CAN socket", -fd);
  }
  fd_ = fd;
  auto fail = [&](Errc code, std::string why, int err) -> Result<void> {
    Close();
    return MakeError(code, std::move(why), err);
  };
  const int index = io_->InterfaceIndex(options_.interface);
  if (index < 0)
    return fail(Errc::kDeviceGone, "no CAN interface " + options_.interface + " (ip link add ... type vcan?)", -index);
  if (!options_.filters.empty()) {
    const int r = io_->SetSockOpt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, options_.filters.data(),
                                  static_cast<socklen_t>(options_.filters.size() * sizeof(can_filter)));
    if (r < 0) return fail(Errc::kIo, "setting the CAN filters failed", -r);
  }
  const can_err_mask_t mask = options_.error_mask != 0 ? options_.error_mask : DefaultCanErrorMask();
  if (int r = io_->SetSockOpt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &mask, sizeof(mask)); r < 0)
    return fail(Errc::kIo, "enabling CAN error frames failed", -r);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = index;
  if (int r = io_->Bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)); r < 0)
    return fail(IsGoneErrno(-r) ? Errc::kDeviceGone : Errc::kIo, "cannot bind to " + options_.interface, -r);
  last_error_.reset();
  return {};
}

void CanPort::Close() {
  if (fd_ >= 0) (void)io_->Close(fd_);
  fd_ = -1;
}

Result<void> CanPort::Send(const can_frame& frame, int timeout_ms) {
  if (fd_ < 0) return MakeError(Errc::kNotOpen, "CAN port " + options_.interface + " is not open");
  const auto deadline = clock_->After(timeout_ms);
  int backoff_ms = 1;
  for (;;) {
    const ssize_t n = io_->Write(fd_, &frame, sizeof(frame));
    if (n == static_cast<ssize_t>(sizeof(frame))) {
      ++stats_.tx_frames;
      PTZCAL_LOG(kLog, kDebug) << options_.interface << ": > " << FormatFrame(frame);
      return {};
    }
    if (n >= 0) return MakeError(Errc::kIo, "short CAN write of " + std::to_string(n) + " bytes");
    const int err = static_cast<int>(-n);
    if (err == ENOBUFS || err == EAGAIN) {
      // A full TX queue (txqueuelen 10 by default, or no ACK from unpowered drives): back off.
      ++stats_.tx_retries;
      const int left = clock_->MsUntil(deadline);
      if (left == 0)
        return MakeError(Errc::kBusy, "CAN TX queue of " + options_.interface + " stays full (" + FormatFrame(frame) + ")", err);
      clock_->SleepForMs(std::min(backoff_ms, left));
      backoff_ms = std::min(backoff_ms * 2, std::max(1, options_.tx_backoff_max_ms));
      continue;
    }
    if (IsGoneErrno(err)) return MakeError(Errc::kDeviceGone, "CAN interface " + options_.interface + " is down", err);
    return MakeError(Errc::kIo, "CAN write failed", err);
  }
}

Result<can_frame> CanPort::Receive(int timeout_ms) {
  if (fd_ < 0) return MakeError(Errc::kNotOpen, "CAN port " + options_.interface + " is not open");
  const auto deadline = clock_->After(timeout_ms);
  for (;;) {
    can_frame frame{};
    const ssize_t n = io_->Read(fd_, &frame, sizeof(frame));
    if (n == -EAGAIN || n == -EWOULDBLOCK) {
      const int left = clock_->MsUntil(deadline);
      if (left == 0) return MakeError(Errc::kTimeout, "no CAN frame within " + std::to_string(timeout_ms) + " ms");
      short revents = 0;
      const int p = PollUntil(*clock_, deadline, [&](int ms) { return io_->Poll(fd_, POLLIN, ms, &revents); });
      if (p == -EINTR) continue;
      if (p < 0) return MakeError(Errc::kIo, "poll on the CAN socket failed", -p);
      if (p == 0) return MakeError(Errc::kTimeout, "no CAN frame within " + std::to_string(timeout_ms) + " ms");
      if ((revents & (POLLERR | POLLHUP | POLLNVAL)) != 0 && (revents & POLLIN) == 0)
        return MakeError(Errc::kDeviceGone, "CAN socket on " + options_.interface + " hung up");
      continue;
    }
    if (n < 0) {
      const int err = static_cast<int>(-n);
      if (IsGoneErrno(err)) return MakeError(Errc::kDeviceGone, "CAN interface " + options_.interface + " is down", err);
      return MakeError(Errc::kIo, "CAN read failed", err);
    }
    if (n == 0) return MakeError(Errc::kDeviceGone, "CAN socket on " + options_.interface + " closed");
    if (n != static_cast<ssize_t>(sizeof(frame)) || frame.len > 8) {
      ++stats_.ignored_frames;
      continue;
    }
    if (auto e = DecodeErrorFrame(frame)) {
      ++stats_.error_frames;
      if (e->bus_off) ++stats_.bus_off;
      if (e->no_ack) ++stats_.no_ack;
      if (e->classes & CAN_ERR_CRTL) ++stats_.controller_problems;
      last_error_ = *e;
      if (e->bus_off) return MakeError(Errc::kDeviceGone, "CAN bus-off on " + options_.interface + ": " + e->description);
      continue;
    }
    if ((frame.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0) {
      ++stats_.ignored_frames;  // CANopen uses 11-bit data frames only
      continue;
    }
    ++stats_.rx_frames;
    PTZCAL_LOG(kLog, kDebug) << options_.interface << ": < " << FormatFrame(frame);
    return frame;
  }
}

}  // namespace ptzcal::drivers
