// SerialIo: the system calls a serial driver needs (open, termios, poll, read, write, ioctl),
// behind a small interface so tests can put a fake behind a SerialPort, in the manner of
// libcamera's V4L2Device wrapper. The real implementation is the only code of the serial drivers
// that calls ::read/::write/::ioctl. Hardware facts: docs/hardware-protocols.md §1.
//
// Every call returns a non-negative result or -errno (the errno is returned, never logged here:
// the first caller with context turns it into a drivers::Error).
#pragma once

#include <poll.h>
#include <sys/types.h>
#include <termios.h>

#include <cstddef>

namespace ptzcal::drivers {

class SerialIo {
 public:
  virtual ~SerialIo() = default;
  virtual int Open(const char* path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual ssize_t Read(int fd, void* buf, size_t n) = 0;
  virtual ssize_t Write(int fd, const void* buf, size_t n) = 0;
  virtual int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) = 0;
  virtual int GetAttr(int fd, termios* tio) = 0;
  virtual int SetAttr(int fd, const termios* tio) = 0;  // TCSANOW
  virtual int Flush(int fd, int queue_selector) = 0;    // TCIFLUSH / TCOFLUSH / TCIOFLUSH
  virtual int Drain(int fd) = 0;                        // tcdrain
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
};

// The real system calls. Stateless; one shared instance.
SerialIo& SystemSerialIo();

}  // namespace ptzcal::drivers
