#include "drivers/serial/serial_io.h"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <cerrno>

namespace ptzcal::drivers {
namespace {

int Ret(long r) { return r < 0 ? -errno : static_cast<int>(r); }

class PosixSerialIo final : public SerialIo {
 public:
  int Open(const char* path, int flags) override { return Ret(::open(path, flags)); }
  int Close(int fd) override { return Ret(::close(fd)); }
  ssize_t Read(int fd, void* buf, size_t n) override {
    ssize_t r = ::read(fd, buf, n);
    return r < 0 ? -errno : r;
  }
  ssize_t Write(int fd, const void* buf, size_t n) override {
    ssize_t r = ::write(fd, buf, n);
    return r < 0 ? -errno : r;
  }
  int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) override { return Ret(::poll(fds, nfds, timeout_ms)); }
  int GetAttr(int fd, termios* tio) override { return Ret(::tcgetattr(fd, tio)); }
  int SetAttr(int fd, const termios* tio) override { return Ret(::tcsetattr(fd, TCSANOW, tio)); }
  int Flush(int fd, int queue_selector) override { return Ret(::tcflush(fd, queue_selector)); }
  int Drain(int fd) override { return Ret(::tcdrain(fd)); }
  int Ioctl(int fd, unsigned long request, void* arg) override { return Ret(::ioctl(fd, request, arg)); }
};

}  // namespace

SerialIo& SystemSerialIo() {
  static PosixSerialIo io;
  return io;
}

}  // namespace ptzcal::drivers
