#include "tests/support/can/fake_can_io.h"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace ptzcal::testing {

FakeCanIo::FakeCanIo(std::string interface_name) : interface_(std::move(interface_name)) {
  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) throw std::runtime_error("socketpair failed");
  driver_fd_ = sv[0];
  bus_fd_ = sv[1];
}

FakeCanIo::~FakeCanIo() {
  for (int fd : sockets_) ::close(fd);
  ::close(driver_fd_);
  ::close(bus_fd_);
}

void FakeCanIo::FailWrites(int n, int err) {
  std::lock_guard lock(mu_);
  fail_writes_ = n;
  fail_errno_ = err;
}
int FakeCanIo::FailedWrites() const {
  std::lock_guard lock(mu_);
  return failed_writes_;
}
std::vector<can_filter> FakeCanIo::Filters() const {
  std::lock_guard lock(mu_);
  return filters_;
}
uint32_t FakeCanIo::ErrorMask() const {
  std::lock_guard lock(mu_);
  return err_mask_;
}
int FakeCanIo::OpenSockets() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(sockets_.size());
}

int FakeCanIo::Socket(int domain, int type, int protocol) {
  if (domain != PF_CAN) return -EAFNOSUPPORT;
  if ((type & 0xF) != SOCK_RAW || protocol != CAN_RAW) return -EPROTONOSUPPORT;
  const int fd = ::fcntl(driver_fd_, F_DUPFD_CLOEXEC, 0);
  if (fd < 0) return -errno;
  if ((type & SOCK_NONBLOCK) != 0) ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  std::lock_guard lock(mu_);
  sockets_.push_back(fd);
  filters_set_ = false;
  filters_.clear();
  err_mask_ = 0;
  return fd;
}

int FakeCanIo::Close(int fd) {
  std::lock_guard lock(mu_);
  auto it = std::find(sockets_.begin(), sockets_.end(), fd);
  if (it == sockets_.end()) return -EBADF;
  sockets_.erase(it);
  ::close(fd);
  return 0;
}

int FakeCanIo::InterfaceIndex(const std::string& name) { return name == interface_ ? kIfIndex : -ENODEV; }

int FakeCanIo::Bind(int fd, const sockaddr* addr, socklen_t length) {
  std::lock_guard lock(mu_);
  if (std::find(sockets_.begin(), sockets_.end(), fd) == sockets_.end()) return -EBADF;
  if (length < static_cast<socklen_t>(sizeof(sockaddr_can))) return -EINVAL;
  const auto* can = reinterpret_cast<const sockaddr_can*>(addr);
  if (can->can_family != AF_CAN) return -EINVAL;
  if (can->can_ifindex != kIfIndex) return -ENODEV;
  return 0;
}

int FakeCanIo::SetSockOpt(int fd, int level, int name, const void* value, socklen_t length) {
  std::lock_guard lock(mu_);
  if (std::find(sockets_.begin(), sockets_.end(), fd) == sockets_.end()) return -EBADF;
  if (level != SOL_CAN_RAW) return -ENOPROTOOPT;
  if (name == CAN_RAW_FILTER) {
    if (length % sizeof(can_filter) != 0 || length / sizeof(can_filter) > CAN_RAW_FILTER_MAX) return -EINVAL;
    filters_.assign(static_cast<const can_filter*>(value), static_cast<const can_filter*>(value) + length / sizeof(can_filter));
    filters_set_ = true;
    return 0;
  }
  if (name == CAN_RAW_ERR_FILTER) {
    if (length != sizeof(can_err_mask_t)) return -EINVAL;
    std::memcpy(&err_mask_, value, sizeof(err_mask_));
    return 0;
  }
  if (name == CAN_RAW_LOOPBACK || name == CAN_RAW_RECV_OWN_MSGS || name == CAN_RAW_FD_FRAMES || name == CAN_RAW_JOIN_FILTERS)
    return 0;
  return -ENOPROTOOPT;
}

bool FakeCanIo::Accepts(const can_frame& f) const {
  if ((f.can_id & CAN_ERR_FLAG) != 0) return (f.can_id & CAN_ERR_MASK & err_mask_) != 0;
  if (!filters_set_) return true;
  for (const auto& flt : filters_) {
    const bool match = (f.can_id & flt.can_mask) == (flt.can_id & flt.can_mask & ~CAN_INV_FILTER);
    if ((flt.can_id & CAN_INV_FILTER) != 0 ? !match : match) return true;
  }
  return false;
}

ssize_t FakeCanIo::Read(int fd, void* buffer, size_t length) {
  for (;;) {
    can_frame f{};
    const ssize_t n = ::recv(fd, &f, sizeof(f), MSG_DONTWAIT);
    if (n < 0) return -errno;
    if (n == 0) return 0;
    std::lock_guard lock(mu_);
    if (n != static_cast<ssize_t>(sizeof(f)) || Accepts(f)) {
      const size_t k = std::min(length, static_cast<size_t>(n));
      std::memcpy(buffer, &f, k);
      return static_cast<ssize_t>(k);
    }
    // Filtered out, as the kernel would never have queued it.
  }
}

ssize_t FakeCanIo::Write(int fd, const void* buffer, size_t length) {
  {
    std::lock_guard lock(mu_);
    if (fail_writes_ > 0) {
      --fail_writes_;
      ++failed_writes_;
      return -fail_errno_;
    }
  }
  if (length != sizeof(can_frame)) return -EINVAL;
  const ssize_t n = ::send(fd, buffer, length, MSG_DONTWAIT | MSG_NOSIGNAL);
  return n >= 0 ? n : -errno;
}

int FakeCanIo::Poll(int fd, short events, int timeout_ms, short* revents) {
  pollfd pfd{fd, events, 0};
  const int r = ::poll(&pfd, 1, timeout_ms);
  if (r < 0) return -errno;
  *revents = pfd.revents;
  return r;
}

}  // namespace ptzcal::testing
