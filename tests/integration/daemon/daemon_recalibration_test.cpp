// Recalibration on the mock camera, end to end through the real ptzcald: the result is compared
// with the mock's hidden truth (daemon/core/config.h MockSection defaults: focal 700 px at zoom 0,
// 2100 px at zoom 1, geometric in between; principal point (326, 236); poly distortion).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <vector>

#include "tests/integration/daemon/daemon_fixture.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

double TrueFocal(double zoom) { return 700.0 * std::pow(3.0, zoom); }

// Runs a job to its end on `c`, returning the final JOB event; the PROGRESS events in `progress`.
json RunJob(JsonClient& c, const json& zooms, int timeout_ms = 600000, std::vector<json>* progress = nullptr) {
  auto r = c.Call({{"command", "recalibrate"}, {"zooms", zooms}});
  EXPECT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "no reply");
  if (!r || (*r)["class"] != "REPLY") return {};
  const int64_t job = (*r)["job"];
  for (;;) {
    auto e = c.Next(timeout_ms);
    if (!e) return {};
    if (progress && (*e)["class"] == "PROGRESS" && (*e)["job"] == job) progress->push_back(*e);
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
  std::vector<json> progress;
  const json done = RunJob(c_, {0.0, 1.0}, 600000, &progress);
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon_->log();
  // Each stage is shown once per zoom setting: once a stage has given way to another, it does not
  // come back (a progress bar would restart it).
  std::map<int, std::vector<std::string>> stages;  // per zoom index, consecutive repeats merged
  for (const json& p : progress) {
    std::vector<std::string>& seq = stages[p.value("zoom_index", -1)];
    if (seq.empty() || seq.back() != p["stage"]) seq.push_back(p["stage"]);
  }
  for (const auto& [zi, seq] : stages) {
    const std::set<std::string> distinct(seq.begin(), seq.end());
    EXPECT_EQ(distinct.size(), seq.size()) << "zoom " << zi << ": " << json(seq).dump();
  }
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

// Runs ptzctl in the background with its stdout and stderr in files; Interrupt() sends it SIGINT
// once its stdout holds `ready` and returns its exit code.
class BackgroundPtzctl {
 public:
  BackgroundPtzctl(const std::string& dir, const std::string& socket, std::vector<std::string> args)
      : out_(dir + "/ptzctl.out"), err_(dir + "/ptzctl.err") {
    pid_ = fork();
    if (pid_ == 0) {
      if (!freopen(out_.c_str(), "w", stdout) || !freopen(err_.c_str(), "w", stderr)) _exit(126);
      std::vector<std::string> a{"ptzctl", "--socket", socket};
      a.insert(a.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& x : a) argv.push_back(x.data());
      argv.push_back(nullptr);
      alarm(300);
      execv(PtzctlPath().c_str(), argv.data());
      _exit(127);
    }
  }
  ~BackgroundPtzctl() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
  }
  bool WaitForOutput(const std::string& text, int timeout_ms = 60000) {
    for (int waited = 0; waited < timeout_ms; waited += 20) {
      if (Read(out_).find(text) != std::string::npos) return true;
      usleep(20000);
    }
    return false;
  }
  int Interrupt() {
    kill(pid_, SIGINT);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
  }
  std::string err() const { return Read(err_); }

 private:
  static std::string Read(const std::string& path) {
    std::ifstream f(path);
    return std::string(std::istreambuf_iterator<char>(f), {});
  }
  std::string out_, err_;
  pid_t pid_ = -1;
};

// Ctrl-C on `ptzctl recalibrate --wait` stops the waiting, not the job, and says so; with
// --cancel-on-interrupt it cancels the job and reports the cancellation.
TEST_F(DaemonRecalibration, InterruptingTheWaitSaysTheJobGoesOnOrCancelsIt) {
  Start(true);
  {
    BackgroundPtzctl ctl(dir_, daemon_->socket_path(), {"recalibrate", "--zoom", "0.5", "--wait"});
    ASSERT_TRUE(ctl.WaitForOutput("job 1 started")) << ctl.err();
    EXPECT_EQ(ctl.Interrupt(), 130);
    const std::string err = ctl.err();
    EXPECT_NE(err.find("job 1 goes on"), std::string::npos) << err;
    EXPECT_NE(err.find("ptzctl cancel 1"), std::string::npos) << err;
  }
  auto st = c_.Call({{"command", "status"}});
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["job"]["id"], 1) << st->dump();
  EXPECT_EQ((*st)["job"]["state"], "running") << st->dump();
  auto cancel = c_.Call({{"command", "cancel"}, {"job", 1}});
  ASSERT_TRUE(cancel && (*cancel)["class"] == "REPLY");
  for (int i = 0; i < 600; ++i) {
    st = c_.Call({{"command", "status"}});
    if (st && (*st)["job"].value("state", "") != "running") break;
    usleep(100000);
  }
  ASSERT_EQ((*st)["job"]["state"], "cancelled") << st->dump();

  BackgroundPtzctl ctl(dir_, daemon_->socket_path(), {"recalibrate", "--zoom", "0.5", "--wait", "--cancel-on-interrupt"});
  ASSERT_TRUE(ctl.WaitForOutput("job 2 started")) << ctl.err();
  EXPECT_EQ(ctl.Interrupt(), 8) << ctl.err();
  EXPECT_NE(ctl.err().find("cancelling job 2"), std::string::npos) << ctl.err();
  st = c_.Call({{"command", "status"}});
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["job"]["job"], 2) << st->dump();
  EXPECT_EQ((*st)["job"]["state"], "cancelled") << st->dump();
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
