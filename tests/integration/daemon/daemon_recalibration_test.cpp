// Recalibration on the mock camera, end to end through the real ptzcald: the result is compared
// with the mock's hidden truth (daemon/core/config.h MockSection defaults: focal 700 px at zoom 0,
// 2100 px at zoom 1, geometric in between; principal point (326, 236); poly distortion).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

double TrueFocal(double zoom) { return 700.0 * std::pow(3.0, zoom); }

// Runs a job to its end on `c`, returning the final JOB event.
json RunJob(JsonClient& c, const json& zooms, int timeout_ms = 600000) {
  auto r = c.Call({{"command", "recalibrate"}, {"zooms", zooms}});
  EXPECT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
  if (!r || (*r)["class"] != "REPLY") return {};
  const int64_t job = (*r)["job"];
  for (;;) {
    auto e = c.Next(timeout_ms);
    if (!e) return {};
    if ((*e)["class"] == "JOB" && (*e)["job"] == job && (*e)["state"] != "running") return *e;
  }
}

// A committed calibration at zoom 0 that a test starts from (values near the truth, as a previous
// recalibration would have left them).
void SeedCalibration(const std::string& state_dir) {
  std::filesystem::create_directories(state_dir);
  const json z{{"zoom", 0.0}, {"zoom_raw", 0.0}, {"fx", 701.0}, {"fy", 701.0}, {"skew", 0.0}, {"cx", 325.0}, {"cy", 237.0},
               {"distortion", {{"model", "poly"}, {"coeffs", {-0.118, 0.019}}}},
               {"stddev", {{"fx", 0.5}, {"fy", 0.5}, {"skew", 0.0}, {"cx", 0.4}, {"cy", 0.4}}},
               {"rms_px", 0.2}, {"frames", 9}, {"pan_scale", 1.0}, {"tilt_scale", 1.0}};
  const json rec{{"schema_version", 1}, {"sequence", 1}, {"job", 1}, {"committed_at", "2026-01-01T00:00:00Z"},
                 {"image_size", {640, 480}}, {"zooms", {z}}};
  std::ofstream(state_dir + "/calibration.json") << rec.dump(2);
}

// Each case runs its own daemon: ctest runs every test in a process of its own.
class DaemonRecalibration : public ::testing::Test {
 protected:
  void Start(bool seed, const std::string& head_toml = "") {
    dir_ = MakeTempDir("ptzcald-recal-");
    daemon_ = std::make_unique<DaemonProcess>(dir_, head_toml + "[recalibration]\nmax_focal_change = 0.5\n");
    if (seed) SeedCalibration(daemon_->state_dir());
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    ASSERT_TRUE(c_.Connect(daemon_->socket_path()));
  }
  void TearDown() override {
    c_.Close();
    if (daemon_) {
      EXPECT_TRUE(daemon_->Stop()) << daemon_->log();
    }
    std::filesystem::remove_all(dir_);
  }

  std::string dir_;
  std::unique_ptr<DaemonProcess> daemon_;
  JsonClient c_;
};

// The same recalibration on the mock head and through the real VISCA and Pelco-D drivers talking
// to the simulated cameras on a pty.
class DaemonRecalibrationHeads : public DaemonRecalibration, public ::testing::WithParamInterface<const char*> {};

INSTANTIATE_TEST_SUITE_P(Heads, DaemonRecalibrationHeads, ::testing::Values("mock", "visca", "pelco-d"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           std::string n = i.param;
                           std::replace(n.begin(), n.end(), '-', '_');
                           return n;
                         });

TEST_P(DaemonRecalibrationHeads, RecoversTheHiddenCameraAtTwoZoomSettings) {
  const std::string head = GetParam();
  Start(false, head == "mock" ? "" : "[ptz]\ndriver = \"" + head + "\"\nsimulate = \"" + head + "\"\n");
  const json done = RunJob(c_, {0.0, 1.0});
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  auto cal = c_.Call({{"command", "calibration"}});
  ASSERT_TRUE(cal && (*cal)["class"] == "REPLY");
  const json& zooms = (*cal)["calibration"]["zooms"];
  ASSERT_EQ(zooms.size(), 2u);
  for (const json& z : zooms) {
    const double zoom = z["zoom"];
    EXPECT_NEAR(z["fx"].get<double>() / TrueFocal(zoom), 1.0, 0.01) << z.dump();
    EXPECT_NEAR(z["cx"].get<double>(), 326.0, 5.0) << z.dump();
    EXPECT_NEAR(z["cy"].get<double>(), 236.0, 5.0) << z.dump();
  }
  // The head is back where it was.
  auto p = c_.Call({{"command", "position"}});
  ASSERT_TRUE(p);
  EXPECT_NEAR((*p)["pan_deg"].get<double>(), 0.0, 0.1);
  EXPECT_NEAR((*p)["tilt_deg"].get<double>(), 0.0, 0.1);
}

TEST_F(DaemonRecalibration, CancelLeavesThePreviousCalibration) {
  Start(true);
  auto before = c_.Call({{"command", "calibration"}});
  ASSERT_TRUE(before && (*before)["class"] == "REPLY");
  auto r = c_.Call({{"command", "recalibrate"}, {"zooms", {0.5}}});
  ASSERT_TRUE(r && (*r)["class"] == "REPLY");
  const int64_t job = (*r)["job"];
  // Cancel once the job is under way (its first progress event).
  for (;;) {
    auto e = c_.Next(60000);
    ASSERT_TRUE(e);
    if ((*e)["class"] == "PROGRESS") break;
  }
  JsonClient other;
  ASSERT_TRUE(other.Connect(daemon_->socket_path()));
  auto busy = other.Call({{"command", "move"}, {"pan_deg", 5.0}});
  ASSERT_TRUE(busy);
  EXPECT_EQ((*busy)["code"], "busy");
  auto cancel = other.Call({{"command", "cancel"}, {"job", job}});
  ASSERT_TRUE(cancel && (*cancel)["class"] == "REPLY") << cancel->dump();
  json end;
  for (;;) {
    auto e = c_.Next(120000);
    ASSERT_TRUE(e);
    if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
      end = *e;
      break;
    }
  }
  EXPECT_EQ(end["state"], "cancelled") << end.dump();
  auto after = c_.Call({{"command", "calibration"}});
  ASSERT_TRUE(after && (*after)["class"] == "REPLY");
  EXPECT_EQ((*after)["calibration"], (*before)["calibration"]);
}

TEST_F(DaemonRecalibration, ZoomModelFromFourSettingsAnswersInBetween) {
  Start(false);
  const json done = RunJob(c_, {0.0, 0.33, 0.66, 1.0});
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  auto cal = c_.Call({{"command", "calibration"}});
  ASSERT_TRUE(cal);
  ASSERT_EQ((*cal)["calibration"]["zooms"].size(), 4u);
  for (double zoom : {0.15, 0.5, 0.8, 0.95}) {
    auto q = c_.Call({{"command", "calibration"}, {"zoom", zoom}});
    ASSERT_TRUE(q && (*q)["class"] == "REPLY") << q->dump();
    EXPECT_NEAR((*q)["at"]["fx"].get<double>() / TrueFocal(zoom), 1.0, 0.02) << zoom;
    EXPECT_FALSE((*q)["at"]["extrapolated"].get<bool>());
  }
  // And the exports a user loads.
  auto y = c_.Call({{"command", "export"}, {"format", "opencv-yaml"}, {"zoom_raw", 8192}});
  ASSERT_TRUE(y && (*y)["class"] == "REPLY");
  EXPECT_NE((*y)["content"].get<std::string>().find("camera_matrix"), std::string::npos);
}

}  // namespace
}  // namespace ptzcal::testing
