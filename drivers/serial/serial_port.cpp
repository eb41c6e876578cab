#include "drivers/serial/serial_port.h"

#include <fcntl.h>
#include <linux/serial.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>
#include <thread>

#include "base/log.h"

namespace ptzcal::drivers {
namespace {

// Debug level: every byte on the wire, in transcript syntax ("> " sent, "< " received), so that a
// log from the field can be replayed as a test (docs/transcripts.md).
PTZCAL_LOG_CATEGORY(kLog, "Serial");

bool IsGoneErrno(int err) { return err == EIO || err == ENXIO || err == ENODEV || err == ENOENT || err == EPIPE; }

}  // namespace

Result<SerialFraming> ParseFraming(std::string_view text) {
  if (text.size() != 3) return MakeError(Errc::kInvalidArgument, "framing '" + std::string(text) + "' is not like 8N1");
  SerialFraming f;
  if (text[0] < '5' || text[0] > '8') return MakeError(Errc::kInvalidArgument, "data bits must be 5..8");
  f.data_bits = text[0] - '0';
  switch (text[1]) {
    case 'N': case 'n': f.parity = Parity::kNone; break;
    case 'E': case 'e': f.parity = Parity::kEven; break;
    case 'O': case 'o': f.parity = Parity::kOdd; break;
    default: return MakeError(Errc::kInvalidArgument, "parity must be N, E or O");
  }
  if (text[2] != '1' && text[2] != '2') return MakeError(Errc::kInvalidArgument, "stop bits must be 1 or 2");
  f.stop_bits = text[2] - '0';
  return f;
}

std::string FormatFraming(const SerialFraming& f) {
  std::string s;
  s += static_cast<char>('0' + f.data_bits);
  s += f.parity == Parity::kNone ? 'N' : (f.parity == Parity::kEven ? 'E' : 'O');
  s += static_cast<char>('0' + f.stop_bits);
  return s;
}

Result<speed_t> BaudToSpeed(int baud) {
  switch (baud) {
    case 2400: return B2400;
    case 4800: return B4800;
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    default: return MakeError(Errc::kInvalidArgument, "baud " + std::to_string(baud) + " not one of 2400..115200");
  }
}

Result<void> ValidateSerialConfig(const SerialConfig& c) {
  if (c.path.empty()) return MakeError(Errc::kInvalidArgument, "no serial device path");
  if (auto s = BaudToSpeed(c.baud); !s) return std::unexpected(s.error());
  if (c.framing.data_bits < 5 || c.framing.data_bits > 8) return MakeError(Errc::kInvalidArgument, "data bits must be 5..8");
  if (c.framing.stop_bits != 1 && c.framing.stop_bits != 2) return MakeError(Errc::kInvalidArgument, "stop bits must be 1 or 2");
  if (c.reconnect_min_ms < 1 || c.reconnect_max_ms < c.reconnect_min_ms)
    return MakeError(Errc::kInvalidArgument, "reconnect backoff must satisfy 1 <= min <= max");
  return {};
}

std::string FindStableAlias(const std::string& device, const std::string& by_id_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::path target = fs::canonical(device, ec);
  if (ec) return {};
  for (fs::directory_iterator it(by_id_dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code ec2;
    if (!it->is_symlink(ec2)) continue;
    if (fs::canonical(it->path(), ec2) == target && !ec2) return it->path().string();
  }
  return {};
}

SerialPort::SerialPort(SerialConfig config, SerialIo& io, Clock* clock)
    : config_(std::move(config)), io_(io), clock_(clock ? clock : &MonotonicClock()) {}

SerialPort::~SerialPort() { Close(); }

void SerialPort::Close() {
  if (fd_.valid()) io_.Close(fd_.release());
  pending_.clear();
}

Error SerialPort::Lost(std::string what, int err) {
  // Close at once so a re-enumerating USB adapter can get its old name back (§1.4).
  Close();
  lost_ = true;
  backoff_ms_ = config_.reconnect_min_ms;
  next_attempt_ = clock_->After(backoff_ms_);
  return Error{Errc::kDeviceGone, err, config_.path + ": " + what};
}

Result<void> SerialPort::Open() {
  if (fd_.valid()) return {};
  if (auto v = ValidateSerialConfig(config_); !v) return v;
  int fd = io_.Open(config_.path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    Errc code = IsGoneErrno(-fd) ? Errc::kDeviceGone : Errc::kIo;
    return MakeError(code, "cannot open " + config_.path, -fd);
  }
  fd_.reset(fd);
  if (auto c = Configure(); !c) {
    Close();
    return c;
  }
  if (ever_opened_) ++reconnect_count_;
  ever_opened_ = true;
  lost_ = false;
  backoff_ms_ = 0;
  return {};
}

Result<void> SerialPort::Configure() {
  termios tio{};
  if (int r = io_.GetAttr(fd_.get(), &tio); r < 0)
    return MakeError(Errc::kIo, config_.path + " is not a terminal (tcgetattr)", -r);
  // Raw mode is mandatory: ICRNL, IXON and ISTRIP corrupt Pelco-D/VISCA bytes (§1.2).
  cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~(CSIZE | PARENB | PARODD | CSTOPB | CRTSCTS);
  static constexpr tcflag_t kSize[] = {CS5, CS6, CS7, CS8};
  tio.c_cflag |= kSize[config_.framing.data_bits - 5];
  if (config_.framing.parity != Parity::kNone) {
    tio.c_cflag |= PARENB;
    if (config_.framing.parity == Parity::kOdd) tio.c_cflag |= PARODD;
    tio.c_iflag |= INPCK;
  }
  if (config_.framing.stop_bits == 2) tio.c_cflag |= CSTOPB;
  // VMIN=1 with O_NONBLOCK: an empty line gives EAGAIN, so read()==0 can only mean end of file
  // (hang-up, unplug). With VMIN=0 a tty read returns 0 for "no data" too and hides the loss.
  tio.c_cc[VMIN] = 1;
  tio.c_cc[VTIME] = 0;
  speed_t speed = *BaudToSpeed(config_.baud);
  cfsetispeed(&tio, speed);
  cfsetospeed(&tio, speed);
  if (int r = io_.SetAttr(fd_.get(), &tio); r < 0) return MakeError(Errc::kIo, "tcsetattr on " + config_.path, -r);
  // tcsetattr succeeds when any change was made: read back what the line really does.
  termios check{};
  if (int r = io_.GetAttr(fd_.get(), &check); r < 0) return MakeError(Errc::kIo, "tcgetattr on " + config_.path, -r);
  bool parity_ok = ((check.c_cflag & PARENB) != 0) == (config_.framing.parity != Parity::kNone) &&
                   ((check.c_cflag & PARODD) != 0) == (config_.framing.parity == Parity::kOdd);
  // A pty, for one, forces CS8 and no parity: refuse rather than run another framing silently.
  if ((check.c_cflag & CSIZE) != kSize[config_.framing.data_bits - 5] || cfgetospeed(&check) != speed || !parity_ok ||
      ((check.c_cflag & CSTOPB) != 0) != (config_.framing.stop_bits == 2) ||
      (check.c_iflag & (ICRNL | IXON | ISTRIP)) != 0)
    return MakeError(Errc::kNotSupported, config_.path + " refused " + std::to_string(config_.baud) + " " +
                                              FormatFraming(config_.framing) + " raw");
  if (config_.assert_dtr) {
    int bits = TIOCM_DTR;
    io_.Ioctl(fd_.get(), TIOCMBIS, &bits);  // ptys and some adapters lack modem lines: not an error
  }
  echo_discard_ = config_.rs485 == Rs485Mode::kDiscardEcho;
  if (config_.rs485 == Rs485Mode::kKernel || config_.rs485 == Rs485Mode::kKernelElseEcho) {
    serial_rs485 rs{};
    rs.flags = SER_RS485_ENABLED | SER_RS485_RTS_ON_SEND;
    int r = io_.Ioctl(fd_.get(), TIOCSRS485, &rs);
    if (r < 0) {
      if (config_.rs485 == Rs485Mode::kKernel)
        return MakeError(Errc::kNotSupported, config_.path + ": the UART does not support TIOCSRS485", -r);
      echo_discard_ = true;
    }
  }
  io_.Flush(fd_.get(), TCIOFLUSH);
  pending_.clear();
  return {};
}

Result<void> SerialPort::EnsureOpen(TimePoint deadline) {
  if (fd_.valid()) return {};
  if (!ever_opened_) return Open();
  for (;;) {
    auto now = clock_->Now();
    if (next_attempt_ > now) {
      if (next_attempt_ > deadline)
        return MakeError(Errc::kDeviceGone, config_.path + " still gone (next reconnect attempt after the deadline)");
      // Backoff between attempts; bounded by the caller's deadline checked above.
      clock_->SleepForNs((next_attempt_ - now).count());
    }
    auto r = Open();
    if (r) return {};
    if (r.error().code != Errc::kDeviceGone && r.error().code != Errc::kIo && r.error().code != Errc::kNotSupported)
      return r;
    backoff_ms_ = std::min(std::max(backoff_ms_ * 2, config_.reconnect_min_ms), config_.reconnect_max_ms);
    next_attempt_ = clock_->After(backoff_ms_);
    if (clock_->Now() >= deadline) return MakeError(Errc::kDeviceGone, config_.path + " still gone: " + r.error().ToString());
  }
}

Result<void> SerialPort::WriteAll(std::span<const uint8_t> bytes, TimePoint deadline) {
  if (!fd_.valid()) return MakeError(lost_ ? Errc::kDeviceGone : Errc::kNotOpen, config_.path + " is not open");
  size_t done = 0;
  while (done < bytes.size()) {
    ssize_t w = io_.Write(fd_.get(), bytes.data() + done, bytes.size() - done);
    if (w > 0) {
      done += static_cast<size_t>(w);
      continue;
    }
    if (w == -EINTR) continue;
    if (w < 0 && w != -EAGAIN) {
      int err = static_cast<int>(-w);
      if (IsGoneErrno(err)) return std::unexpected(Lost("write failed", err));
      return MakeError(Errc::kIo, "write to " + config_.path, err);
    }
    pollfd p{fd_.get(), POLLOUT, 0};
    int r = PollUntil(*clock_, deadline, [&](int ms) { return io_.Poll(&p, 1, ms); });
    if (r < 0 && r != -EINTR) return MakeError(Errc::kIo, "poll on " + config_.path, -r);
    if (r == 0) return MakeError(Errc::kTimeout, "write to " + config_.path + " did not complete (" +
                                                     std::to_string(done) + "/" + std::to_string(bytes.size()) + " bytes)");
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) return std::unexpected(Lost("hung up during write", EIO));
  }
  PTZCAL_LOG(kLog, kDebug) << config_.path << ": > " << HexBytes(bytes);
  if (echo_discard_) return DiscardEcho(bytes, deadline);
  return {};
}

Result<void> SerialPort::DiscardEcho(std::span<const uint8_t> sent, TimePoint deadline) {
  // Read back exactly what we sent (a blind flush could throw away the start of a fast reply).
  std::vector<uint8_t> echo;
  echo.reserve(sent.size());
  uint8_t buf[256];
  while (echo.size() < sent.size()) {
    auto n = ReadRaw(buf, deadline);
    if (!n) {
      if (n.error().code == Errc::kTimeout)
        return MakeError(Errc::kTimeout, "RS-485 echo incomplete (" + std::to_string(echo.size()) + "/" +
                                             std::to_string(sent.size()) + " bytes): is echo mode right for this adapter?");
      return std::unexpected(n.error());
    }
    echo.insert(echo.end(), buf, buf + *n);
  }
  if (!std::equal(sent.begin(), sent.end(), echo.begin())) {
    pending_.clear();
    return MakeError(Errc::kGarbledReply, "RS-485 echo differs from what was sent (bus collision?)");
  }
  pending_.assign(echo.begin() + static_cast<long>(sent.size()), echo.end());
  return {};
}

Result<size_t> SerialPort::ReadRaw(std::span<uint8_t> out, TimePoint deadline) {
  for (;;) {
    ssize_t n = io_.Read(fd_.get(), out.data(), out.size());
    if (n > 0) {
      PTZCAL_LOG(kLog, kDebug) << config_.path << ": < " << HexBytes(out.first(static_cast<size_t>(n)));
      return static_cast<size_t>(n);
    }
    if (n == 0) return std::unexpected(Lost("end of file (unplugged?)", 0));
    if (n == -EINTR) continue;
    if (n != -EAGAIN) {
      int err = static_cast<int>(-n);
      if (IsGoneErrno(err)) return std::unexpected(Lost("read failed", err));
      return MakeError(Errc::kIo, "read from " + config_.path, err);
    }
    pollfd p{fd_.get(), POLLIN, 0};
    int r = PollUntil(*clock_, deadline, [&](int ms) { return io_.Poll(&p, 1, ms); });
    if (r < 0 && r != -EINTR) return MakeError(Errc::kIo, "poll on " + config_.path, -r);
    if (r == 0) return MakeError(Errc::kTimeout, "no reply on " + config_.path);
    if ((p.revents & POLLIN) == 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)))
      return std::unexpected(Lost("hung up", EIO));
  }
}

Result<size_t> SerialPort::ReadSome(std::span<uint8_t> out, TimePoint deadline) {
  if (!fd_.valid()) return MakeError(lost_ ? Errc::kDeviceGone : Errc::kNotOpen, config_.path + " is not open");
  if (!pending_.empty()) {
    size_t n = std::min(out.size(), pending_.size());
    std::copy_n(pending_.begin(), n, out.begin());
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(n));
    return n;
  }
  return ReadRaw(out, deadline);
}

Result<void> SerialPort::FlushInput() {
  if (!fd_.valid()) return MakeError(lost_ ? Errc::kDeviceGone : Errc::kNotOpen, config_.path + " is not open");
  pending_.clear();
  if (int r = io_.Flush(fd_.get(), TCIFLUSH); r < 0) {
    if (IsGoneErrno(-r)) return std::unexpected(Lost("flush failed", -r));
    return MakeError(Errc::kIo, "tcflush on " + config_.path, -r);
  }
  return {};
}

}  // namespace ptzcal::drivers
