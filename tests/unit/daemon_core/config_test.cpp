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
TEST(Config, ReadsTheTelemetrySection) {
  auto none = ParseConfig("", "t.toml");
  ASSERT_TRUE(none) << none.error();
  EXPECT_EQ(none->telemetry.textfile, "");
  EXPECT_EQ(none->telemetry.interval_s, 15);
  auto c = ParseConfig("[telemetry]\ntextfile = \"/var/lib/prometheus/node-exporter/ptzcal.prom\"\ninterval_s = 60\n",
                       "t.toml");
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->telemetry.textfile, "/var/lib/prometheus/node-exporter/ptzcal.prom");
  EXPECT_EQ(c->telemetry.interval_s, 60);
}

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
      {"[telemetry]\ntextfile = \"ptzcal.prom\"\n", "telemetry.textfile"},
      {"[telemetry]\ntextfile = \"/var/lib/node-exporter/ptzcal.txt\"\n", "telemetry.textfile"},
      {"[telemetry]\ninterval_s = 0\n", "telemetry.interval_s"},
      {"[telemetry]\nintervals = 5\n", "telemetry.intervals"},
  };
  for (const Case& k : cases) {
    auto c = ParseConfig(k.toml, "t.toml");
    ASSERT_FALSE(c) << k.toml;
    EXPECT_NE(c.error().find(k.key), std::string::npos) << c.error();
    EXPECT_EQ(c.error().rfind("t.toml", 0), 0u) << c.error();
  }
}

// The mock's realism keys, on a 30x head with every fault set.
TEST(Config, ReadsTheMockRealismKeys) {
  auto c = ParseConfig(R"(
[mock]
focal_wide_px = 900
zoom_focal_table = [[0, 700], [0.3, 2000], [0.6, 7000.5], [1, 21000]]
principal_point_shift_px = [8, -6.5]
distortion_coeffs = [-0.10, 0.0]
distortion_tele_coeffs = [0.01, -0.002]
pan_encoder_scale = 1.004
tilt_encoder_scale = 0.997
tilt_encoder_offset_deg = 0.7
collimation_deg = 0.3
trunnion_deg = -0.2
camera_roll_deg = 0.5
position_latency_ms = 150
backlash_deg = 0.1
)", "t.toml");
  ASSERT_TRUE(c) << c.error();
  const MockSection& m = c->mock;
  ASSERT_EQ(m.zoom_focal_table.size(), 4u);
  EXPECT_DOUBLE_EQ(m.zoom_focal_table[2].first, 0.6);
  EXPECT_DOUBLE_EQ(m.zoom_focal_table[2].second, 7000.5);
  // The table overrides the end keys.
  EXPECT_DOUBLE_EQ(m.focal_wide_px, 700.0);
  EXPECT_DOUBLE_EQ(m.focal_tele_px, 21000.0);
  EXPECT_DOUBLE_EQ(m.principal_point_shift_px[0], 8.0);
  EXPECT_DOUBLE_EQ(m.principal_point_shift_px[1], -6.5);
  ASSERT_EQ(m.distortion_tele_coeffs.size(), 2u);
  EXPECT_DOUBLE_EQ(m.distortion_tele_coeffs[1], -0.002);
  EXPECT_DOUBLE_EQ(m.tilt_encoder_offset_deg, 0.7);
  EXPECT_DOUBLE_EQ(m.collimation_deg, 0.3);
  EXPECT_DOUBLE_EQ(m.trunnion_deg, -0.2);
  EXPECT_DOUBLE_EQ(m.camera_roll_deg, 0.5);
  EXPECT_DOUBLE_EQ(m.position_latency_ms, 150.0);
  EXPECT_DOUBLE_EQ(m.backlash_deg, 0.1);
}

TEST(Config, MockRealismDefaultsAreTheIdealHead) {
  auto c = ParseConfig("", "t.toml");
  ASSERT_TRUE(c) << c.error();
  const MockSection& m = c->mock;
  EXPECT_TRUE(m.zoom_focal_table.empty());
  EXPECT_TRUE(m.distortion_tele_coeffs.empty());
  EXPECT_EQ(m.principal_point_shift_px[0], 0.0);
  EXPECT_EQ(m.principal_point_shift_px[1], 0.0);
  EXPECT_EQ(m.tilt_encoder_offset_deg, 0.0);
  EXPECT_EQ(m.collimation_deg + m.trunnion_deg + m.camera_roll_deg, 0.0);
  EXPECT_EQ(m.position_latency_ms, 0.0);
  EXPECT_EQ(m.backlash_deg, 0.0);
}

TEST(Config, MockRealismErrorsNameTheKey) {
  struct Case {
    const char* toml;
    const char* key;
    const char* what;
  } cases[] = {
      {"[mock]\nzoom_focal_table = [[0, 700], [0.5, 600], [1, 2000]]\n", "mock.zoom_focal_table[1]", "monotone"},
      {"[mock]\nzoom_focal_table = [[0, 700], [0, 800], [1, 2000]]\n", "mock.zoom_focal_table[1]", "increase"},
      {"[mock]\nzoom_focal_table = [[0.1, 700], [1, 2000]]\n", "mock.zoom_focal_table", "zoom 0"},
      {"[mock]\nzoom_focal_table = [[0, 700]]\n", "mock.zoom_focal_table", "pairs"},
      {"[mock]\nzoom_focal_table = [[0, 700, 1], [1, 2000]]\n", "mock.zoom_focal_table[0]", "[zoom, focal_px]"},
      {"[mock]\nzoom_focal_table = [[0, \"wide\"], [1, 2000]]\n", "mock.zoom_focal_table[0]", "number"},
      {"[mock]\nzoom_focal_table = 700\n", "mock.zoom_focal_table", "array"},
      {"[mock]\nprincipal_point_shift_px = [8]\n", "mock.principal_point_shift_px", "[dx, dy]"},
      {"[mock]\ndistortion_tele_coeffs = [0.1]\n", "mock.distortion_tele_coeffs", "as many"},
      {"[mock]\nbacklash_deg = -0.1\n", "mock.backlash_deg", "must be in"},
      {"[mock]\nposition_latency_ms = \"slow\"\n", "mock.position_latency_ms", "number"},
      {"[mock]\ncollimation_deg = 20\n", "mock.collimation_deg", "must be in"},
  };
  for (const Case& k : cases) {
    auto c = ParseConfig(k.toml, "t.toml");
    ASSERT_FALSE(c) << k.toml;
    EXPECT_NE(c.error().find(std::string(k.key) + ":"), std::string::npos) << c.error();
    EXPECT_NE(c.error().find(k.what), std::string::npos) << c.error();
  }
}

TEST(Config, SyntaxErrorGivesLineAndColumn) {
  auto c = ParseConfig("[daemon]\nsocket = \n", "t.toml");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("t.toml:2:"), std::string::npos) << c.error();
}

}  // namespace
}  // namespace ptzcal::daemon
