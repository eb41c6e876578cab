// V4l2Io: the system calls the V4L2 capture and UVC PTZ drivers make (open, close, ioctl, mmap,
// munmap, poll), behind one small interface so that tests put a fake with the kernel's semantics
// behind them (tests/support/v4l2/fake_v4l2_io.h). Hardware reference: docs/hardware.md and the
// V4L2 streaming I/O chapter (docs/hardware-protocols.md section 5).
//
// Every call returns the errno as a negative value and stays silent (libcamera's V4L2Device::ioctl
// habit): the caller has the context to say what failed.
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <string>

namespace ptzcal::drivers {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;

  // A new file descriptor, or -errno.
  virtual int Open(const std::string& path, int flags) = 0;
  // 0 or -errno.
  virtual int Close(int fd) = 0;
  // 0 (or the ioctl's non-negative result) or -errno. EINTR is retried inside.
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  // Maps `length` bytes at `offset` of the device, PROT_READ | PROT_WRITE, MAP_SHARED. 0 or -errno.
  virtual int Mmap(int fd, size_t length, off_t offset, void** addr) = 0;
  // 0 or -errno.
  virtual int Munmap(void* addr, size_t length) = 0;
  // Waits at most timeout_ms for `events` on fd: > 0 with *revents set, 0 on timeout, or -errno.
  virtual int Poll(int fd, short events, int timeout_ms, short* revents) = 0;
};

// The real system calls; the only code in the project that calls ::ioctl and ::mmap on a video node.
V4l2Io& SystemV4l2Io();

}  // namespace ptzcal::drivers
