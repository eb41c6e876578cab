// At debug level the CAN port logs every frame it sends and receives, as candump writes them.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "base/log.h"
#include "drivers/can/can_port.h"
#include "tests/support/can/fake_can_io.h"

namespace ptzcal::drivers {
namespace {

class CaptureSink final : public LogSink {
 public:
  void Write(const LogCategory& category, LogLevel, std::string_view text) override {
    if (category.name() == "Can") lines.emplace_back(text);
  }
  std::vector<std::string> lines;
};

TEST(CanWireLog, FramesAreDumpedAtDebugLevel) {
  testing::FakeCanIo io;
  CanPortOptions o;
  o.interface = io.InterfaceName();
  CanPort port(o, &io);
  ASSERT_TRUE(port.Open());
  CaptureSink sink;
  SetLogSink(&sink);
  ASSERT_TRUE(SetLogLevel("Can", LogLevel::kDebug));
  ASSERT_TRUE(port.Send(MakeFrame(0x605, {0x40, 0x41, 0x60, 0x00}), 100));
  const can_frame reply = MakeFrame(0x585, {0x4B, 0x41, 0x60, 0x00, 0x37, 0x02});
  ASSERT_EQ(::write(io.BusFd(), &reply, sizeof reply), static_cast<ssize_t>(sizeof reply));
  ASSERT_TRUE(port.Receive(1000));
  SetLogSink(nullptr);
  SetLogLevel("Can", LogLevel::kInfo);
  ASSERT_EQ(sink.lines.size(), 2u);
  EXPECT_EQ(sink.lines[0], o.interface + ": > " + FormatFrame(MakeFrame(0x605, {0x40, 0x41, 0x60, 0x00})));
  EXPECT_EQ(sink.lines[1], o.interface + ": < " + FormatFrame(reply));
  EXPECT_NE(sink.lines[1].find("585 [6] 4B 41 60 00 37 02"), std::string::npos) << sink.lines[1];
}

}  // namespace
}  // namespace ptzcal::drivers
