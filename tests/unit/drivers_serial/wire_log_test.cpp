// At debug level the serial port logs every byte on the wire in transcript syntax ("> " sent,
// "< " received), through the one sink of base/log.h; at info level it logs nothing.
#include <gtest/gtest.h>

#include <mutex>
#include <string>
#include <vector>

#include "base/log.h"
#include "drivers/serial/pty.h"
#include "drivers/serial/serial_port.h"

namespace ptzcal::drivers {
namespace {

class CaptureSink final : public LogSink {
 public:
  void Write(const LogCategory& category, LogLevel level, std::string_view text) override {
    lines.push_back(category.name() + "/" + std::string(ToString(level)) + ": " + std::string(text));
  }
  std::vector<std::string> lines;
};

TEST(WireLog, SerialBytesAreDumpedAtDebugLevelOnly) {
  auto pty = Pty::Create();
  ASSERT_TRUE(pty);
  SerialConfig c;
  c.path = pty->slave_path();
  SerialPort port(c);
  ASSERT_TRUE(port.Open());
  CaptureSink sink;
  SetLogSink(&sink);
  ASSERT_TRUE(SetLogLevel("Serial", LogLevel::kInfo));
  const uint8_t cmd[] = {0x81, 0x01, 0x06, 0x04, 0xFF};
  ASSERT_TRUE(port.WriteAll(cmd, MonotonicClock().After(1000)));
  EXPECT_TRUE(sink.lines.empty()) << sink.lines.front();

  ASSERT_TRUE(SetLogLevel("Serial", LogLevel::kDebug));
  ASSERT_TRUE(port.WriteAll(cmd, MonotonicClock().After(1000)));
  const uint8_t ack[] = {0x90, 0x41, 0xFF};
  ASSERT_EQ(::write(pty->master(), ack, sizeof ack), 3);
  uint8_t buf[8];
  size_t got = 0;
  while (got < 3) {
    auto n = port.ReadSome(std::span<uint8_t>(buf + got, sizeof buf - got), MonotonicClock().After(1000));
    ASSERT_TRUE(n) << n.error().ToString();
    got += *n;
  }
  SetLogSink(nullptr);
  SetLogLevel("Serial", LogLevel::kInfo);
  ASSERT_GE(sink.lines.size(), 2u);
  EXPECT_EQ(sink.lines[0], "Serial/debug: " + c.path + ": > 81 01 06 04 FF");
  std::string received;
  for (size_t i = 1; i < sink.lines.size(); ++i) received += sink.lines[i] + "\n";
  // One read may deliver the reply in pieces; each piece is one line.
  EXPECT_NE(received.find(c.path + ": < 90"), std::string::npos) << received;
}

}  // namespace
}  // namespace ptzcal::drivers
