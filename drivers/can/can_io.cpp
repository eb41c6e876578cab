#include "drivers/can/can_io.h"

#include <net/if.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>

namespace ptzcal::drivers {
namespace {

class SystemCanIoImpl final : public CanIo {
 public:
  int Socket(int domain, int type, int protocol) override {
    const int fd = ::socket(domain, type, protocol);
    return fd >= 0 ? fd : -errno;
  }
  int Close(int fd) override { return ::close(fd) == 0 ? 0 : -errno; }
  int InterfaceIndex(const std::string& name) override {
    const unsigned index = ::if_nametoindex(name.c_str());
    return index > 0 ? static_cast<int>(index) : -errno;
  }
  int Bind(int fd, const sockaddr* addr, socklen_t length) override {
    return ::bind(fd, addr, length) == 0 ? 0 : -errno;
  }
  int SetSockOpt(int fd, int level, int name, const void* value, socklen_t length) override {
    return ::setsockopt(fd, level, name, value, length) == 0 ? 0 : -errno;
  }
  ssize_t Read(int fd, void* buffer, size_t length) override {
    ssize_t n;
    do {
      n = ::read(fd, buffer, length);
    } while (n < 0 && errno == EINTR);
    return n >= 0 ? n : -errno;
  }
  ssize_t Write(int fd, const void* buffer, size_t length) override {
    ssize_t n;
    do {
      n = ::write(fd, buffer, length);
    } while (n < 0 && errno == EINTR);
    return n >= 0 ? n : -errno;
  }
  int Poll(int fd, short events, int timeout_ms, short* revents) override {
    pollfd pfd{fd, events, 0};
    const int r = ::poll(&pfd, 1, timeout_ms);
    if (r < 0) return -errno;
    *revents = pfd.revents;
    return r;
  }
};

}  // namespace

CanIo& SystemCanIo() {
  static SystemCanIoImpl io;
  return io;
}

}  // namespace ptzcal::drivers
