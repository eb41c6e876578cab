#include "drivers/v4l2/v4l2_io.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>

namespace ptzcal::drivers {
namespace {

class SystemV4l2IoImpl final : public V4l2Io {
 public:
  int Open(const std::string& path, int flags) override {
    const int fd = ::open(path.c_str(), flags);
    return fd >= 0 ? fd : -errno;
  }

  int Close(int fd) override { return ::close(fd) == 0 ? 0 : -errno; }

  int Ioctl(int fd, unsigned long request, void* arg) override {
    int ret;
    do {
      ret = ::ioctl(fd, request, arg);
    } while (ret < 0 && errno == EINTR);
    return ret >= 0 ? ret : -errno;
  }

  int Mmap(int fd, size_t length, off_t offset, void** addr) override {
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_SHARED, fd, offset);
    if (p == MAP_FAILED) return -errno;
    *addr = p;
    return 0;
  }

  int Munmap(void* addr, size_t length) override { return ::munmap(addr, length) == 0 ? 0 : -errno; }

  int Poll(int fd, short events, int timeout_ms, short* revents) override {
    pollfd pfd{fd, events, 0};
    const int ret = ::poll(&pfd, 1, timeout_ms);
    if (ret < 0) return -errno;
    *revents = pfd.revents;
    return ret;
  }
};

}  // namespace

V4l2Io& SystemV4l2Io() {
  static SystemV4l2IoImpl io;
  return io;
}

}  // namespace ptzcal::drivers
