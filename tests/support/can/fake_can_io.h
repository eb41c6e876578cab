// FakeCanIo: SocketCAN behind the CanIo interface, carried on a SOCK_SEQPACKET socketpair of
// 16-byte struct can_frame records (hardware-protocols.md 4.1: record boundaries are kept). The
// driver's socket is one end; the far end (BusFd) is the bus, where Cia402DriveSim or a test
// script sits. Kernel semantics kept: EAFNOSUPPORT for another family, ENODEV for an unknown
// interface, CAN_RAW_FILTER / CAN_RAW_ERR_FILTER applied on receive (error frames only when
// subscribed), and injectable ENOBUFS on write (a full TX queue).
#pragma once

#include <linux/can.h>

#include <mutex>
#include <string>
#include <vector>

#include "drivers/can/can_io.h"

namespace ptzcal::testing {

class FakeCanIo final : public drivers::CanIo {
 public:
  explicit FakeCanIo(std::string interface_name = "fakecan0");
  ~FakeCanIo() override;
  FakeCanIo(const FakeCanIo&) = delete;
  FakeCanIo& operator=(const FakeCanIo&) = delete;

  // The bus end of the socketpair (owned by this object; valid for its lifetime).
  int BusFd() const { return bus_fd_; }
  const std::string& InterfaceName() const { return interface_; }

  // The next n writes fail with err (ENOBUFS: TX queue full).
  void FailWrites(int n, int err);
  int FailedWrites() const;
  std::vector<can_filter> Filters() const;
  uint32_t ErrorMask() const;
  int OpenSockets() const;

  int Socket(int domain, int type, int protocol) override;
  int Close(int fd) override;
  int InterfaceIndex(const std::string& name) override;
  int Bind(int fd, const sockaddr* addr, socklen_t length) override;
  int SetSockOpt(int fd, int level, int name, const void* value, socklen_t length) override;
  ssize_t Read(int fd, void* buffer, size_t length) override;
  ssize_t Write(int fd, const void* buffer, size_t length) override;
  int Poll(int fd, short events, int timeout_ms, short* revents) override;

 private:
  bool Accepts(const can_frame& frame) const;

  static constexpr int kIfIndex = 7;
  std::string interface_;
  int driver_fd_ = -1;  // the socketpair end handed out (dup'ed) by Socket()
  int bus_fd_ = -1;
  mutable std::mutex mu_;
  std::vector<int> sockets_;
  bool filters_set_ = false;
  std::vector<can_filter> filters_;
  uint32_t err_mask_ = 0;
  int fail_writes_ = 0;
  int fail_errno_ = 0;
  int failed_writes_ = 0;
};

}  // namespace ptzcal::testing
