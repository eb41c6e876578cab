// The head's own geometry and pointing, end to end through the real ptzcald on a mock head with
// every fault a real one has: encoder scales and a tilt index error, collimation, trunnion and
// camera roll, a report that lags the motion by 150 ms, and 0.1 deg of backlash. The checks use
// the mock's truth only: the hidden camera built from the same [mock] keys, and the head's true
// pose as the mock writes it for tests (PTZCAL_MOCK_TRUTH_FILE), never the daemon's model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <Eigen/Geometry>

#include "calib/core/distortion_inverse.h"
#include "daemon/core/config.h"
#include "daemon/ptzcald/hardware.h"
#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

constexpr const char* kHeadErrorsToml =
    "[recalibration]\nzoom_settings = [0, 0.5, 1]\n"
    "[mock]\nfocal_wide_px = 700\nfocal_tele_px = 4200\ndistortion = \"poly\"\ndistortion_coeffs = [-0.08, 0.0]\n"
    "pan_encoder_scale = 1.004\ntilt_encoder_scale = 0.997\ntilt_encoder_offset_deg = 0.7\n"
    "collimation_deg = 0.3\ntrunnion_deg = 0.2\ncamera_roll_deg = 0.5\n"
    "position_latency_ms = 150\nbacklash_deg = 0.1\n";

// One daemon and one committed calibration for all the checks: the recalibration takes minutes,
// and ctest runs each test case in a process of its own, so the checks are one test case.
class DaemonHead : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(MakeTempDir("ptzcald-head-"));
    truth_file_ = new std::string(*dir_ + "/truth.json");
    setenv("PTZCAL_MOCK_TRUTH_FILE", truth_file_->c_str(), 1);
    daemon_ = new DaemonProcess(*dir_, kHeadErrorsToml);
    ASSERT_TRUE(daemon_->Start()) << daemon_->log();
    auto cfg = daemon::ParseConfig(kHeadErrorsToml, "test");
    ASSERT_TRUE(cfg) << cfg.error();
    camera_ = new drivers::SyntheticCamera(daemon::MockCameraFromConfig(cfg->mock));
    mock_ = new daemon::MockSection(cfg->mock);
    JsonClient c;
    ASSERT_TRUE(c.Connect(daemon_->socket_path()));
    auto r = c.Call({{"command", "recalibrate"}});
    ASSERT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
    for (;;) {
      auto e = c.Next(1200000);
      ASSERT_TRUE(e) << daemon_->log();
      if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
        job_end_ = new json(*e);
        break;
      }
    }
  }
  static void TearDownTestSuite() {
    if (daemon_) daemon_->Stop();
    delete daemon_;
    daemon_ = nullptr;
    unsetenv("PTZCAL_MOCK_TRUTH_FILE");
    if (dir_) std::filesystem::remove_all(*dir_);
    delete dir_;
    delete truth_file_;
    delete camera_;
    delete mock_;
    delete job_end_;
  }
  void SetUp() override {
    ASSERT_TRUE(job_end_ && (*job_end_)["state"] == "done") << (job_end_ ? job_end_->dump() : "") << daemon_->log();
    ASSERT_TRUE(c_.Connect(daemon_->socket_path()));
  }

  // The head's true pose now (the output side of its axes), as the mock reports it to tests.
  static json TruePose() {
    std::ifstream f(*truth_file_);
    return json::parse(f);
  }

  void CheckHeadTerms();
  void CheckCenter(double zoom);
  void CheckProject();
  void CheckCenterErrors();

  static std::string* dir_;
  static std::string* truth_file_;
  static DaemonProcess* daemon_;
  static drivers::SyntheticCamera* camera_;
  static daemon::MockSection* mock_;
  static json* job_end_;
  JsonClient c_;
};
std::string* DaemonHead::dir_ = nullptr;
std::string* DaemonHead::truth_file_ = nullptr;
DaemonProcess* DaemonHead::daemon_ = nullptr;
drivers::SyntheticCamera* DaemonHead::camera_ = nullptr;
daemon::MockSection* DaemonHead::mock_ = nullptr;
json* DaemonHead::job_end_ = nullptr;

TEST_F(DaemonHead, HeadTermsPointingAndProjection) {
  {
    SCOPED_TRACE("head terms");
    CheckHeadTerms();
  }
  for (double zoom : {0.0, 0.5, 1.0}) {
    SCOPED_TRACE("center at zoom " + std::to_string(zoom));
    CheckCenter(zoom);
  }
  {
    SCOPED_TRACE("project");
    CheckProject();
  }
  {
    SCOPED_TRACE("center errors");
    CheckCenterErrors();
  }
}

void DaemonHead::CheckHeadTerms() {
  auto cal = c_.Call({{"command", "calibration"}});
  ASSERT_TRUE(cal && (*cal)["class"] == "REPLY");
  const json& head = (*cal)["calibration"]["head"];
  ASSERT_TRUE(head.is_object()) << cal->dump();
  // The record's meaning is true = scale x reported + offset; the mock reports scale x true + offset.
  const std::map<std::string, double> truth{
      {"pan_scale", 1.0 / mock_->pan_encoder_scale},
      {"tilt_scale", 1.0 / mock_->tilt_encoder_scale},
      {"tilt_offset_deg", -mock_->tilt_encoder_offset_deg / mock_->tilt_encoder_scale},
      {"collimation_deg", mock_->collimation_deg},
      {"trunnion_deg", mock_->trunnion_deg},
      {"camera_roll_deg", mock_->camera_roll_deg}};
  for (const auto& [term, value] : truth) {
    const bool scale = term.find("scale") != std::string::npos;
    ASSERT_TRUE(head[term].is_number()) << term << " unpinned: " << head.dump();
    const double sd = head["stddev"][term];
    EXPECT_LT(sd, scale ? 0.0005 : 0.05) << term;
    EXPECT_NEAR(head[term].get<double>(), value, std::max(3 * sd, scale ? 0.0005 : 0.05)) << term << " " << head.dump();
  }
  for (const json& z : (*cal)["calibration"]["zooms"]) {
    EXPECT_DOUBLE_EQ(z["pan_scale"].get<double>(), head["pan_scale"].get<double>());
    EXPECT_DOUBLE_EQ(z["tilt_scale"].get<double>(), head["tilt_scale"].get<double>());
    const double zoom = z["zoom"];
    const calib::Intrinsics k = camera_->IntrinsicsAt(zoom);
    EXPECT_NEAR(z["fx"].get<double>() / k.fx, 1.0, 0.01) << z.dump();
    const double tol = zoom <= 0.5 ? 2.0 : std::max(5.0, 3 * z["stddev"]["cx"].get<double>());
    EXPECT_NEAR(z["cx"].get<double>(), k.cx, tol) << z.dump();
    EXPECT_NEAR(z["cy"].get<double>(), k.cy, zoom <= 0.5 ? 2.0 : std::max(5.0, 3 * z["stddev"]["cy"].get<double>()))
        << z.dump();
  }
}

// After `center --wait` on a pixel, the scene point seen there sits at the true principal point.
void DaemonHead::CheckCenter(double zoom) {
  const double tol_px = zoom == 0.0 ? 1.0 : 2.0;
  auto m = c_.Call({{"command", "move"}, {"pan_deg", 10.0}, {"tilt_deg", 5.0}, {"zoom", zoom}, {"wait", true}}, 60000);
  ASSERT_TRUE(m && (*m)["class"] == "REPLY") << (m ? m->dump() : "no reply");
  const calib::Intrinsics k = camera_->IntrinsicsAt(zoom);
  const calib::Distortion d = camera_->DistortionAt(zoom);
  std::mt19937 rng(11 + static_cast<int>(zoom * 10));
  std::uniform_real_distribution<double> u(0.1 * 640, 0.9 * 640), v(0.1 * 480, 0.9 * 480);
  for (int i = 0; i < 10; ++i) {
    const Eigen::Vector2d pixel(u(rng), v(rng));
    const json before = TruePose();
    // The scene direction the true camera sees at that pixel.
    auto und = calib::UndistortPixel(k, d, pixel);
    ASSERT_TRUE(und);
    const Eigen::Vector3d ray = k.K().inverse() * und->point.homogeneous();
    const Eigen::Vector3d dir = camera_->BaseFromCam(before["pan_deg"], before["tilt_deg"]) * ray.normalized();
    auto r = c_.Call({{"command", "center"}, {"u", pixel.x()}, {"v", pixel.y()}, {"wait", true}}, 60000);
    ASSERT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
    EXPECT_TRUE((*r)["settled"].get<bool>());
    const json after = TruePose();
    const Eigen::Vector3d in_cam = camera_->BaseFromCam(after["pan_deg"], after["tilt_deg"]).transpose() * dir;
    ASSERT_GT(in_cam.z(), 0);
    const Eigen::Vector2d landed = calib::DistortPixel(k, d, (k.K() * in_cam).hnormalized());
    EXPECT_LT((landed - Eigen::Vector2d(k.cx, k.cy)).norm(), tol_px)
        << "pixel " << pixel.transpose() << " landed at " << landed.transpose() << "; reply " << r->dump();
  }
}

// `project` of the current pose is the principal point; of a pose off the frame, null.
void DaemonHead::CheckProject() {
  auto m = c_.Call({{"command", "move"}, {"pan_deg", 0.0}, {"tilt_deg", 0.0}, {"zoom", 0.0}, {"wait", true}}, 60000);
  ASSERT_TRUE(m && (*m)["class"] == "REPLY");
  const json pos = (*m)["position"];
  auto p = c_.Call({{"command", "project"}, {"pan_deg", pos["pan_deg"]}, {"tilt_deg", pos["tilt_deg"]}});
  ASSERT_TRUE(p && (*p)["class"] == "REPLY") << p->dump();
  auto cal = c_.Call({{"command", "calibration"}});
  const json z0 = (*cal)["calibration"]["zooms"][0];
  EXPECT_NEAR((*p)["pixel"]["u"].get<double>(), z0["cx"].get<double>(), 1e-6);
  EXPECT_NEAR((*p)["pixel"]["v"].get<double>(), z0["cy"].get<double>(), 1e-6);
  auto off = c_.Call({{"command", "project"}, {"pan_deg", 120.0}, {"tilt_deg", 0.0}});
  ASSERT_TRUE(off && (*off)["class"] == "REPLY");
  EXPECT_TRUE((*off)["pixel"].is_null());
  // A small offset to the right appears to the right of the centre.
  auto right = c_.Call({{"command", "project"}, {"pan_deg", pos["pan_deg"].get<double>() + 5.0}, {"tilt_deg", pos["tilt_deg"]}});
  ASSERT_TRUE(right && (*right)["pixel"].is_object());
  EXPECT_GT((*right)["pixel"]["u"].get<double>(), z0["cx"].get<double>() + 50);
}

void DaemonHead::CheckCenterErrors() {
  auto bad = c_.Call({{"command", "center"}, {"u", 700.0}, {"v", 100.0}});
  ASSERT_TRUE(bad);
  EXPECT_EQ((*bad)["code"], "bad-argument") << bad->dump();
  // At the pan limit, a pixel at the right edge asks for more pan than the limits allow.
  auto m = c_.Call({{"command", "move"}, {"pan_deg", 169.0}, {"tilt_deg", 0.0}, {"zoom", 0.0}, {"wait", true}}, 60000);
  ASSERT_TRUE(m && (*m)["class"] == "REPLY") << m->dump();
  auto before = c_.Call({{"command", "position"}});
  auto far = c_.Call({{"command", "center"}, {"u", 630.0}, {"v", 240.0}, {"wait", true}});
  ASSERT_TRUE(far);
  EXPECT_EQ((*far)["code"], "out-of-limits") << far->dump();
  auto after = c_.Call({{"command", "position"}});
  EXPECT_EQ((*before)["pan_deg"], (*after)["pan_deg"]);  // nothing was sent
}

}  // namespace
}  // namespace ptzcal::testing
