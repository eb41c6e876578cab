// Online monitoring on the mock: with the mock's true calibration committed, frames before and
// after a move agree with the prediction; with a focal length 8% off they do not, and the daemon
// says so with a DRIFT event.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "daemon/core/calibration_record.h"
#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

// The mock's defaults (daemon/core/config.h MockSection) at zoom 0.
daemon::CalibrationRecord MockTruth(double focal_scale) {
  daemon::ZoomCalibration z;
  z.zoom = 0.0;
  z.zoom_raw = 0.0;
  z.intrinsics = {700.0 * focal_scale, 700.0 * focal_scale, 0.0, 326.0, 236.0};
  z.distortion.model = calib::DistortionModel::kPoly;
  z.distortion.coeffs = {-0.12, 0.02, 0.0};
  z.stddev = {0.5, 0.5, 0.0, 0.5, 0.5};
  z.rms_px = 0.3;
  z.frames = 9;
  daemon::CalibrationRecord r;
  r.sequence = 1;
  r.job = 1;
  r.committed_at = "2026-01-01T00:00:00Z";
  r.image_size = {640, 480};
  r.zooms = {z};
  return r;
}

double DriftAfterMove(double focal_scale) {
  const std::string dir = MakeTempDir("ptzcald-monitor-");
  std::filesystem::create_directories(dir + "/state");
  std::ofstream(dir + "/state/calibration.json") << daemon::ToJson(MockTruth(focal_scale)).dump(2);
  DaemonProcess d(dir, "[monitor]\ndrift_threshold_px = 2.0\naction = \"warn\"\n");
  EXPECT_TRUE(d.Start()) << d.log();
  JsonClient sub, c;
  EXPECT_TRUE(sub.Connect(d.socket_path()));
  EXPECT_TRUE(c.Connect(d.socket_path()));
  EXPECT_TRUE(sub.Call({{"command", "subscribe"}, {"events", {"drift"}}}));
  auto r = c.Call({{"command", "move"}, {"pan_deg", 12.0}, {"tilt_deg", 4.0}, {"wait", true}}, 30000);
  EXPECT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
  double drift = -1.0;
  for (int i = 0; i < 20; ++i) {
    auto e = sub.Next(2000);
    if (e && (*e)["class"] == "DRIFT") {
      drift = (*e)["disagreement_px"].get<double>();
      EXPECT_EQ((*e)["over_threshold"].get<bool>(), drift > 2.0);
      break;
    }
  }
  EXPECT_TRUE(d.Stop());
  std::filesystem::remove_all(dir);
  return drift;
}

TEST(DaemonMonitor, TrueCalibrationAgreesWithTheImages) {
  const double drift = DriftAfterMove(1.0);
  ASSERT_GE(drift, 0.0) << "no DRIFT event";
  EXPECT_LT(drift, 0.5);
}

TEST(DaemonMonitor, AWrongFocalLengthIsReportedAsDrift) {
  const double drift = DriftAfterMove(1.08);
  ASSERT_GE(drift, 0.0) << "no DRIFT event";
  EXPECT_GT(drift, 2.0);
}

}  // namespace
}  // namespace ptzcal::testing
