#include "drivers/visca/visca_transport.h"

#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace ptzcal::drivers::visca {

SerialViscaTransport::SerialViscaTransport(SerialConfig config, SerialIo& io, Clock* clock)
    : port_(std::move(config), io, clock) {}

Result<void> SerialViscaTransport::Open() {
  framer_.Reset();
  return port_.Open();
}

Result<bool> SerialViscaTransport::EnsureOpen(TimePoint deadline) {
  if (port_.IsOpen()) return false;
  framer_.Reset();
  if (auto r = port_.EnsureOpen(deadline); !r) return std::unexpected(r.error());
  return true;
}

Result<void> SerialViscaTransport::Send(const Packet& packet) {
  last_ = packet;
  // 16 bytes at 2400 baud take 67 ms; allow a generous multiple.
  return port_.WriteAll(packet, port_.clock().After(500));
}

Result<Packet> SerialViscaTransport::Receive(TimePoint deadline) {
  uint8_t buf[64];
  for (;;) {
    if (auto p = framer_.Next()) return std::move(p->bytes);
    auto n = port_.ReadSome(buf, deadline);
    if (!n) return std::unexpected(n.error());
    framer_.Feed(std::span<const uint8_t>(buf, *n));
  }
}

void SerialViscaTransport::DropInput() {
  framer_.Reset();
  (void)port_.FlushInput();
}

UdpViscaTransport::UdpViscaTransport(UdpOptions options, Clock* clock)
    : options_(std::move(options)), clock_(clock ? clock : &MonotonicClock()) {}

Result<void> UdpViscaTransport::Open() {
  if (fd_.valid()) return {};
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  std::string port = std::to_string(options_.port);
  if (int e = ::getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &res); e != 0 || !res)
    return MakeError(Errc::kInvalidArgument, "cannot resolve " + options_.host + ": " + gai_strerror(e));
  int fd = ::socket(res->ai_family, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) {
    ::freeaddrinfo(res);
    return MakeError(Errc::kIo, "socket", errno);
  }
  fd_.reset(fd);
  int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  int err = errno;
  ::freeaddrinfo(res);
  if (rc != 0) {
    fd_.reset();
    return MakeError(Errc::kIo, "connect to " + Name(), err);
  }
  // RESET zeroes the camera's sequence counter; our first message then carries 1.
  auto d = EncodeIp(IpReset(0));
  if (auto r = SendDatagram(*d); !r) return r;
  auto deadline = clock_->After(options_.reset_timeout_ms);
  for (;;) {
    auto got = ReceiveDatagram(deadline);
    if (!got) {
      fd_.reset();
      return MakeError(got.error().code, Name() + ": no answer to VISCA over IP RESET (" + got.error().message + ")");
    }
    auto p = DecodeIp(*got);
    if (p && p->type == IpType::kControlReply && p->payload.size() == 1 && p->payload[0] == 0x01) break;
  }
  sequence_ = 0;
  return {};
}

Result<bool> UdpViscaTransport::EnsureOpen(TimePoint) {
  if (fd_.valid()) return false;
  if (auto r = Open(); !r) return std::unexpected(r.error());
  return true;
}

Result<void> UdpViscaTransport::SendDatagram(const std::vector<uint8_t>& d) {
  ssize_t n = ::send(fd_.get(), d.data(), d.size(), 0);
  if (n < 0) return MakeError(errno == ECONNREFUSED ? Errc::kDeviceGone : Errc::kIo, "send to " + Name(), errno);
  if (static_cast<size_t>(n) != d.size()) return MakeError(Errc::kIo, "short datagram to " + Name());
  return {};
}

Result<void> UdpViscaTransport::Send(const Packet& packet) {
  if (!fd_.valid()) return MakeError(Errc::kNotOpen, Name() + " is not open");
  IpPacket p;
  p.type = IsInquiry(packet) ? IpType::kInquiry : IpType::kCommand;
  p.sequence = ++sequence_;
  p.payload = packet;
  auto d = EncodeIp(p);
  if (!d) return std::unexpected(d.error());
  last_datagram_ = *d;
  return SendDatagram(*d);
}

Result<void> UdpViscaTransport::Retransmit() {
  if (last_datagram_.empty()) return MakeError(Errc::kInvalidArgument, "nothing to retransmit");
  ++retransmissions_;
  return SendDatagram(last_datagram_);  // the same sequence number: the camera runs it once
}

Result<std::vector<uint8_t>> UdpViscaTransport::ReceiveDatagram(TimePoint deadline) {
  std::vector<uint8_t> buf(1500);
  for (;;) {
    ssize_t n = ::recv(fd_.get(), buf.data(), buf.size(), 0);
    if (n >= 0) {
      buf.resize(static_cast<size_t>(n));
      return buf;
    }
    if (errno == EINTR) continue;
    if (errno != EAGAIN && errno != EWOULDBLOCK) {
      int err = errno;
      return MakeError(err == ECONNREFUSED ? Errc::kDeviceGone : Errc::kIo, "recv from " + Name(), err);
    }
    pollfd p{fd_.get(), POLLIN, 0};
    int r = PollUntil(*clock_, deadline, [&](int ms) {
      const int n = ::poll(&p, 1, ms);
      return n < 0 ? -errno : n;
    });
    if (r < 0 && r != -EINTR) return MakeError(Errc::kIo, "poll", -r);
    if (r == 0) return MakeError(Errc::kTimeout, "no datagram from " + Name());
  }
}

Result<Packet> UdpViscaTransport::Receive(TimePoint deadline) {
  for (;;) {
    auto d = ReceiveDatagram(deadline);
    if (!d) return std::unexpected(d.error());
    auto p = DecodeIp(*d);
    if (!p) continue;  // not a VISCA over IP datagram: ignore
    if (p->type == IpType::kReply) return std::move(p->payload);
    if (p->type == IpType::kControlReply && p->payload.size() == 2 && p->payload[0] == 0x0F)
      return MakeError(Errc::kDeviceError, Name() + (p->payload[1] == 0x01 ? ": abnormal sequence number" : ": abnormal message type"));
  }
}

void UdpViscaTransport::DropInput() {
  uint8_t buf[1500];
  while (fd_.valid() && ::recv(fd_.get(), buf, sizeof buf, MSG_DONTWAIT) > 0) {
  }
}

}  // namespace ptzcal::drivers::visca
