// CanIo: the system calls the SocketCAN port makes (socket, bind, setsockopt, read, write, poll,
// close, and the interface-name lookup), behind one small interface so that tests put a
// SOCK_SEQPACKET socketpair carrying struct can_frame records behind it
// (tests/support/can/fake_can_io.h). SocketCAN facts: docs/hardware-protocols.md 4.1.
//
// Every call returns the errno as a negative value and stays silent; the caller has the context.
#pragma once

#include <sys/socket.h>
#include <sys/types.h>

#include <cstddef>
#include <string>

namespace ptzcal::drivers {

class CanIo {
 public:
  virtual ~CanIo() = default;

  virtual int Socket(int domain, int type, int protocol) = 0;  // fd or -errno
  virtual int Close(int fd) = 0;
  virtual int InterfaceIndex(const std::string& name) = 0;  // > 0 or -errno
  virtual int Bind(int fd, const sockaddr* addr, socklen_t length) = 0;
  virtual int SetSockOpt(int fd, int level, int name, const void* value, socklen_t length) = 0;
  virtual ssize_t Read(int fd, void* buffer, size_t length) = 0;         // bytes or -errno
  virtual ssize_t Write(int fd, const void* buffer, size_t length) = 0;  // bytes or -errno
  // > 0 with *revents set, 0 on timeout, or -errno.
  virtual int Poll(int fd, short events, int timeout_ms, short* revents) = 0;
};

// The real system calls; the only code in the project that calls ::socket(PF_CAN, ...).
CanIo& SystemCanIo();

}  // namespace ptzcal::drivers
