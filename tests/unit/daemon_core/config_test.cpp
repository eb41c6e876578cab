#include "daemon/core/config.h"

#include <gtest/gtest.h>

namespace ptzcal::daemon {
namespace {

TEST(Config, EmptyFileGivesTheMockDefaults) {
  auto c = ParseConfig("", "t.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->ptz.driver, "mock");
  EXPECT_EQ(c->frames.source, "mock");
  EXPECT_LT(c->limits.pan_min_deg, c->limits.pan_max_deg);
}

TEST(Config, ReadsEverySection) {
  auto c = ParseConfig(R"(
[daemon]
socket = "/tmp/x.sock"
state_directory = "/tmp/state"
[ptz]
driver = "visca"
device = "/dev/serial/by-id/usb-FTDI"
baud = 9600
address = 1
[frames]
source = "v4l2"
device = "/dev/video0"
[limits]
pan_min_deg = -90
pan_max_deg = 90.5
[recalibration]
zoom_settings = [0.0, 0.25, 0.5, 1]
distortion = "piecewise"
[monitor]
action = "recalibrate"
)", "t.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->daemon.socket_path, "/tmp/x.sock");
  EXPECT_EQ(c->ptz.driver, "visca");
  EXPECT_EQ(c->ptz.options.Integer("baud"), 9600);
  EXPECT_EQ(c->ptz.options.String("device"), "/dev/serial/by-id/usb-FTDI");
  EXPECT_EQ(c->ptz.options.String("framing"), "8N1");  // the driver table's default, filled in
  EXPECT_EQ(c->frames.options.String("device"), "/dev/video0");
  EXPECT_DOUBLE_EQ(c->limits.pan_max_deg, 90.5);
  ASSERT_EQ(c->recalibration.zoom_settings.size(), 4u);
  EXPECT_EQ(c->recalibration.distortion, "piecewise");
  EXPECT_EQ(c->monitor.action, "recalibrate");
}

// Each message names the key, so the operator knows what to fix.
TEST(Config, ErrorsNameTheKey) {
  struct Case {
    const char* toml;
    const char* key;
  } cases[] = {
      {"[limits]\npan_min_deg = \"left\"\n", "limits.pan_min_deg"},
      {"[limits]\npan_min_deg = 10\npan_max_deg = 5\n", "limits.pan_min_deg"},
      {"[limits]\npan_maxx_deg = 5\n", "limits.pan_maxx_deg"},
      {"[ptz]\ndriver = \"telepathy\"\n", "ptz.driver"},
      {"[ptz]\ndriver = \"pelco-d\"\n", "ptz.device"},
      {"[recalibration]\nzoom_settings = [0.5, \"x\"]\n", "recalibration.zoom_settings[1]"},
      {"[recalibration]\nzoom_settings = [1.5]\n", "recalibration.zoom_settings[0]"},
      {"[frames]\nsource = \"v4l2\"\n", "frames.device"},
      {"[bogus]\n", "bogus"},
      {"limits = 3\n", "limits"},
      {"[mock]\nfocal_wide_px = nan\n", "mock.focal_wide_px"},
  };
  for (const Case& k : cases) {
    auto c = ParseConfig(k.toml, "t.toml");
    ASSERT_FALSE(c) << k.toml;
    EXPECT_NE(c.error().find(k.key), std::string::npos) << c.error();
    EXPECT_EQ(c.error().rfind("t.toml", 0), 0u) << c.error();
  }
}

TEST(Config, SyntaxErrorGivesLineAndColumn) {
  auto c = ParseConfig("[daemon]\nsocket = \n", "t.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("t.toml:2:"), std::string::npos) << c.error();
}

}  // namespace
}  // namespace ptzcal::daemon
