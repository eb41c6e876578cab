// SerialPort on a real pty (openpty): raw mode passes every byte value untouched, reads and
// writes are bounded by their deadlines, a hang-up is reported as kDeviceGone and the port comes
// back through a stable symlink when the device re-appears; RS-485 through a fake SerialIo
// (TIOCSRS485 accepted or refused, echo read back and compared).
#include <fcntl.h>
#include <linux/serial.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <thread>
#include <vector>

#include "drivers/serial/pty.h"
#include "drivers/serial/serial_port.h"

namespace ptzcal::drivers {
namespace {

using Bytes = std::vector<uint8_t>;
using std::chrono::milliseconds;

std::chrono::steady_clock::time_point In(int ms) { return std::chrono::steady_clock::now() + milliseconds(ms); }

Bytes ReadMaster(int fd, size_t n, int timeout_ms) {
  Bytes out;
  auto deadline = In(timeout_ms);
  while (out.size() < n && std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, MonotonicClock().MsUntil(deadline)) <= 0) break;
    uint8_t buf[256];
    ssize_t r = ::read(fd, buf, sizeof buf);
    if (r > 0) out.insert(out.end(), buf, buf + r);
  }
  return out;
}

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/ptzcal-serial-XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string path(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

TEST(SerialPortTest, RawModePassesEveryByteValueBothWays) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  c.baud = 9600;
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  // 0x0D (ICRNL), 0x11/0x13 (IXON), bytes with bit 7 (ISTRIP), 0x0A (ONLCR) must all survive.
  Bytes all(256);
  for (int i = 0; i < 256; ++i) all[i] = static_cast<uint8_t>(i);
  ASSERT_TRUE(port.WriteAll(all, In(1000)));
  EXPECT_EQ(ReadMaster(pty->master(), 256, 1000), all);
  ASSERT_EQ(::write(pty->master(), all.data(), all.size()), 256);
  Bytes got;
  uint8_t buf[300];
  while (got.size() < 256) {
    auto n = port.ReadSome(buf, In(1000));
    ASSERT_TRUE(n) << n.error().ToString();
    got.insert(got.end(), buf, buf + *n);
  }
  EXPECT_EQ(got, all);
}

// Records what the port sets and gives it back, as a UART that supports every framing does.
class TermiosIo final : public SerialIo {
 public:
  int Open(const char*, int) override { return 100; }
  int Close(int) override { return 0; }
  ssize_t Read(int, void*, size_t) override { return -EAGAIN; }
  ssize_t Write(int, const void*, size_t n) override { return static_cast<ssize_t>(n); }
  int Poll(pollfd*, nfds_t, int) override { return 0; }
  int GetAttr(int, termios* tio) override {
    *tio = set_;
    return 0;
  }
  int SetAttr(int, const termios* tio) override {
    set_ = *tio;
    return 0;
  }
  int Flush(int, int) override { return 0; }
  int Drain(int) override { return 0; }
  int Ioctl(int, unsigned long, void*) override { return -ENOTTY; }
  termios set_{};
};

TEST(SerialPortTest, ConfiguresEveryBaudOnAPty) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  for (int baud : {2400, 4800, 9600, 19200, 38400, 57600, 115200})
    for (const char* framing : {"8N1", "8N2"}) {
      SerialConfig c;
      c.path = pty->slave_path();
      c.baud = baud;
      c.framing = *ParseFraming(framing);
      SerialPort port(c);
      ASSERT_TRUE(port.Open()) << baud << " " << framing;
      termios t{};
      ASSERT_EQ(::tcgetattr(port.fd(), &t), 0);
      EXPECT_EQ(cfgetospeed(&t), *BaudToSpeed(baud));
      EXPECT_EQ(cfgetispeed(&t), *BaudToSpeed(baud));
      EXPECT_EQ((t.c_cflag & CSIZE), static_cast<tcflag_t>(CS8));
      EXPECT_EQ((t.c_cflag & CSTOPB) != 0, framing[2] == '2');
      EXPECT_EQ(t.c_lflag & (ICANON | ECHO | ISIG), 0u);
      EXPECT_EQ(t.c_iflag & (ICRNL | IXON | ISTRIP), 0u);
      EXPECT_EQ(t.c_cflag & CRTSCTS, 0u);
    }
}

TEST(SerialPortTest, ParityFramingsAreSetOrRefusedNeverIgnored) {
  for (const char* framing : {"8N1", "8E1", "7O2", "7E1", "8O2"}) {
    TermiosIo io;
    SerialConfig c;
    c.path = "/dev/fake";
    c.framing = *ParseFraming(framing);
    SerialPort port(c, io);
    ASSERT_TRUE(port.Open()) << framing;
    const termios& t = io.set_;
    EXPECT_EQ((t.c_cflag & CSIZE), static_cast<tcflag_t>(framing[0] == '8' ? CS8 : CS7)) << framing;
    EXPECT_EQ((t.c_cflag & PARENB) != 0, framing[1] != 'N') << framing;
    EXPECT_EQ((t.c_cflag & PARODD) != 0, framing[1] == 'O') << framing;
    EXPECT_EQ((t.c_cflag & CSTOPB) != 0, framing[2] == '2') << framing;
    EXPECT_EQ(FormatFraming(c.framing), framing);
  }
  // A pty cannot do parity or 7 data bits: the port says so instead of running 8N1.
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  for (const char* framing : {"8E1", "7O1"}) {
    SerialConfig c;
    c.path = pty->slave_path();
    c.framing = *ParseFraming(framing);
    auto r = SerialPort(c).Open();
    ASSERT_FALSE(r) << framing;
    EXPECT_EQ(r.error().code, Errc::kNotSupported);
  }
  EXPECT_FALSE(BaudToSpeed(1200));
  EXPECT_FALSE(ParseFraming("9N1"));
  EXPECT_FALSE(ParseFraming("8X1"));
  EXPECT_FALSE(ParseFraming("8N3"));
  SerialConfig bad;
  bad.path = pty->slave_path();
  bad.baud = 12345;
  EXPECT_EQ(SerialPort(bad).Open().error().code, Errc::kInvalidArgument);
}

TEST(SerialPortTest, ReadTimesOutAtTheDeadline) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  uint8_t buf[8];
  auto t0 = std::chrono::steady_clock::now();
  auto r = port.ReadSome(buf, In(50));
  auto waited = std::chrono::steady_clock::now() - t0;
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kTimeout);
  EXPECT_GE(waited, milliseconds(45));
  EXPECT_LT(waited, milliseconds(1000));
}

TEST(SerialPortTest, MissingDeviceIsDeviceGone) {
  SerialConfig c;
  c.path = "/nonexistent/ttyPTZ";
  auto r = SerialPort(c).Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  c.path = "/dev/null";  // exists but is no terminal
  EXPECT_EQ(SerialPort(c).Open().error().code, Errc::kIo);
}

TEST(SerialPortTest, HangUpIsDeviceGoneAndReconnectsThroughTheStableLink) {
  TempDir dir;
  std::string link = dir.path("ttyPTZ");
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  ASSERT_TRUE(PointSymlink(link, pty->slave_path()));
  SerialConfig c;
  c.path = link;
  c.reconnect_min_ms = 5;
  c.reconnect_max_ms = 20;
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  pty->HangUp();
  ::unlink(link.c_str());  // udev removes the by-id link of an unplugged adapter
  uint8_t buf[8];
  auto r = port.ReadSome(buf, In(500));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
  EXPECT_FALSE(port.IsOpen());
  EXPECT_TRUE(port.lost());
  // Still gone: EnsureOpen gives up at its deadline.
  auto t0 = std::chrono::steady_clock::now();
  auto e = port.EnsureOpen(In(60));
  EXPECT_FALSE(e);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, milliseconds(1000));
  // The adapter re-enumerates under a new name; the by-id style link follows it.
  auto again = Pty::Create();
  ASSERT_TRUE(again);
  ASSERT_TRUE(PointSymlink(link, again->slave_path()));
  ASSERT_TRUE(port.EnsureOpen(In(1000)));
  EXPECT_EQ(port.reconnect_count(), 1);
  Bytes hello = {0x81, 0x09, 0x06, 0x12, 0xFF};
  ASSERT_TRUE(port.WriteAll(hello, In(500)));
  EXPECT_EQ(ReadMaster(again->master(), hello.size(), 1000), hello);
  EXPECT_EQ(FindStableAlias(again->slave_path(), dir.path("")), link);
}

TEST(SerialPortTest, WriteAfterHangUpIsDeviceGone) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  pty->HangUp();
  Bytes b = {0xFF, 0x01, 0x00, 0x00, 0x00, 0x00, 0x01};
  auto r = port.WriteAll(b, In(200));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kDeviceGone);
}

TEST(SerialPortTest, EchoDiscardReadsBackOurBytesAndKeepsTheReply) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  c.rs485 = Rs485Mode::kDiscardEcho;
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  EXPECT_TRUE(port.echo_discard());
  Bytes q = {0xFF, 0x01, 0x00, 0x51, 0x00, 0x00, 0x52};
  Bytes reply = {0xFF, 0x01, 0x00, 0x59, 0x00, 0x00, 0x5A};
  // The bus echoes the query and the reply follows in the same burst.
  std::thread peer([&] {
    Bytes got = ReadMaster(pty->master(), q.size(), 1000);
    Bytes burst = got;
    burst.insert(burst.end(), reply.begin(), reply.end());
    ASSERT_EQ(::write(pty->master(), burst.data(), burst.size()), static_cast<ssize_t>(burst.size()));
  });
  ASSERT_TRUE(port.WriteAll(q, In(1000)));
  peer.join();
  Bytes got;
  uint8_t buf[32];
  while (got.size() < reply.size()) {
    auto n = port.ReadSome(buf, In(1000));
    ASSERT_TRUE(n);
    got.insert(got.end(), buf, buf + *n);
  }
  EXPECT_EQ(got, reply);
}

TEST(SerialPortTest, EchoMismatchIsReportedAndMissingEchoTimesOut) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  c.rs485 = Rs485Mode::kDiscardEcho;
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  Bytes q = {0xFF, 0x01, 0x00, 0x51, 0x00, 0x00, 0x52};
  std::thread peer([&] {
    Bytes got = ReadMaster(pty->master(), q.size(), 1000);
    got[3] ^= 0x10;  // a collision corrupts the echo
    ASSERT_EQ(::write(pty->master(), got.data(), got.size()), static_cast<ssize_t>(got.size()));
  });
  auto r = port.WriteAll(q, In(1000));
  peer.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kGarbledReply);
  auto t = port.WriteAll(q, In(50));  // nobody echoes now
  ASSERT_FALSE(t);
  EXPECT_EQ(t.error().code, Errc::kTimeout);
}

// A fake behind the syscall interface: the real pty for everything but TIOCSRS485.
class Rs485Io final : public SerialIo {
 public:
  explicit Rs485Io(bool supported) : supported_(supported) {}
  int Open(const char* path, int flags) override { return real_.Open(path, flags); }
  int Close(int fd) override { return real_.Close(fd); }
  ssize_t Read(int fd, void* buf, size_t n) override { return real_.Read(fd, buf, n); }
  ssize_t Write(int fd, const void* buf, size_t n) override { return real_.Write(fd, buf, n); }
  int Poll(pollfd* fds, nfds_t nfds, int timeout_ms) override { return real_.Poll(fds, nfds, timeout_ms); }
  int GetAttr(int fd, termios* tio) override { return real_.GetAttr(fd, tio); }
  int SetAttr(int fd, const termios* tio) override { return real_.SetAttr(fd, tio); }
  int Flush(int fd, int q) override { return real_.Flush(fd, q); }
  int Drain(int fd) override { return real_.Drain(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    if (request != TIOCSRS485) return real_.Ioctl(fd, request, arg);
    last_flags = static_cast<serial_rs485*>(arg)->flags;
    ++rs485_calls;
    return supported_ ? 0 : -ENOTTY;
  }
  int rs485_calls = 0;
  uint32_t last_flags = 0;

 private:
  bool supported_;
  SerialIo& real_ = SystemSerialIo();
};

TEST(SerialPortTest, KernelRs485WhereSupportedElseEchoDiscard) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  c.rs485 = Rs485Mode::kKernelElseEcho;
  Rs485Io yes(true);
  SerialPort a(c, yes);
  ASSERT_TRUE(a.Open());
  EXPECT_EQ(yes.rs485_calls, 1);
  EXPECT_TRUE(yes.last_flags & SER_RS485_ENABLED);
  EXPECT_FALSE(a.echo_discard());
  a.Close();
  Rs485Io no(false);
  SerialPort b(c, no);
  ASSERT_TRUE(b.Open());
  EXPECT_TRUE(b.echo_discard());
  b.Close();
  c.rs485 = Rs485Mode::kKernel;
  SerialPort strict(c, no);
  auto r = strict.Open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, Errc::kNotSupported);
}

}  // namespace
}  // namespace ptzcal::drivers
