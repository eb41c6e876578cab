// The IP camera path through the real programs: `ptzcal sim-ip` runs a simulated ONVIF camera
// with its RTSP stream (a camera unlike the mock's default: another focal length and image
// size); ptzcald, configured with [ptz] driver = "onvif" and [frames] source = "rtsp", moves it
// over ONVIF, takes its frames over RTSP and recalibrates; the committed focal length is compared
// with the simulated camera's. And GStreamer is mapped by a daemon only when its frames come over
// RTSP.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "tests/integration/daemon/daemon_fixture.h"
#include "tools/onvif_sim/onvif_sim_server.h"
#include "tools/onvif_sim/simulated_head.h"
#include "tools/rtsp_sim/rtsp_sim_server.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

// `ptzcal sim-ip` as a child process, its URLs read from what it prints.
class SimIp {
 public:
  explicit SimIp(std::vector<std::string> args) {
    int out[2];
    if (pipe(out) != 0) return;
    pid_ = fork();
    if (pid_ == 0) {
      dup2(out[1], 1);
      close(out[0]);
      close(out[1]);
      std::vector<char*> argv;
      static std::string tool = std::string(PTZCAL_BINARY_DIR) + "/tools/ptzcal/ptzcal";
      static std::string sub = "sim-ip";
      argv.push_back(tool.data());
      argv.push_back(sub.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(tool.c_str(), argv.data());
      _exit(127);
    }
    close(out[1]);
    fd_ = out[0];
  }
  ~SimIp() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      int status = 0;
      for (int i = 0; i < 50 && waitpid(pid_, &status, WNOHANG) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (waitpid(pid_, &status, WNOHANG) == 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, &status, 0);
      }
    }
    if (fd_ >= 0) close(fd_);
  }
  // Reads until both URLs were printed, or the timeout.
  bool WaitReady(int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (onvif_.empty() || rtsp_.empty()) {
      const int left = static_cast<int>(
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count());
      if (left <= 0) return false;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, left) <= 0) return false;
      char buf[4096];
      const ssize_t n = read(fd_, buf, sizeof buf);
      if (n <= 0) return false;
      text_.append(buf, static_cast<size_t>(n));
      std::istringstream lines(text_);
      std::string line;
      while (std::getline(lines, line)) {
        if (line.rfind("onvif: ", 0) == 0) onvif_ = line.substr(7);
        if (line.rfind("rtsp: ", 0) == 0) rtsp_ = line.substr(6);
      }
    }
    return true;
  }
  const std::string& onvif_url() const { return onvif_; }
  const std::string& rtsp_url() const { return rtsp_; }
  const std::string& output() const { return text_; }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  std::string text_, onvif_, rtsp_;
};

json RunJob(JsonClient& c, const json& zooms, int timeout_ms) {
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

bool MapsGstreamer(pid_t pid) {
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  std::string line;
  while (std::getline(maps, line))
    if (line.find("libgstreamer-1.0") != std::string::npos) return true;
  return false;
}

// The simulated camera: not the mock's 700 px / 640x480.
constexpr double kFocalPx = 880.0;

TEST(IpCamera, RecalibrationOverOnvifAndRtspRecoversTheSimulatedFocalLength) {
  SimIp sim({"--onvif-port", "0", "--rtsp-port", "0", "--size", "560x420", "--focal-px", std::to_string(kFocalPx),
             "--fps", "10", "--seed", "3"});
  ASSERT_TRUE(sim.WaitReady(30000)) << sim.output();
  const std::string dir = MakeTempDir("ptzcald-ip-");
  DaemonProcess daemon(dir, "[ptz]\ndriver = \"onvif\"\nurl = \"" + sim.onvif_url() +
                                "\"\nusername = \"admin\"\npassword = \"secret\"\n"
                                "pan_range_deg = [-170.0, 170.0]\ntilt_range_deg = [-30.0, 90.0]\n\n[frames]\nsource = \"rtsp\"\nurl = \"" +
                                sim.rtsp_url() + "\"\n\n[recalibration]\nmax_focal_change = 0.5\n");
  ASSERT_TRUE(daemon.Start()) << daemon.log();
  JsonClient c;
  ASSERT_TRUE(c.Connect(daemon.socket_path()));
  auto status = c.Call({{"command", "status"}});
  ASSERT_TRUE(status);
  EXPECT_EQ((*status)["device_error"], "") << status->dump() << "\n" << daemon.log();
  EXPECT_EQ((*status)["frames"].get<std::string>().rfind("rtsp[", 0), 0u) << status->dump();
  const auto t0 = std::chrono::steady_clock::now();
  const json done = RunJob(c, {0.0}, 240000);
  const double took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(done.value("state", ""), "done") << done.dump() << "\n" << daemon.log();
  EXPECT_TRUE(MapsGstreamer(daemon.pid())) << "frames came over RTSP without GStreamer?";
  auto cal = c.Call({{"command", "calibration"}});
  ASSERT_TRUE(cal && (*cal)["class"] == "REPLY") << (cal ? cal->dump() : "");
  const json& zooms = (*cal)["calibration"]["zooms"];
  ASSERT_EQ(zooms.size(), 1u) << cal->dump();
  const double fx = zooms[0]["fx"];
  std::printf("%s\n", zooms[0].dump().c_str());
  std::printf("recalibration over ONVIF + RTSP: fx %.3f px (truth %.1f, error %.3f%%) in %.1f s\n", fx, kFocalPx,
              100.0 * (fx / kFocalPx - 1.0), took_s);
  EXPECT_NEAR(fx / kFocalPx, 1.0, 0.01) << zooms[0].dump();
  EXPECT_NEAR(zooms[0]["cx"].get<double>(), 280.0, 6.0) << zooms[0].dump();
  EXPECT_NEAR(zooms[0]["cy"].get<double>(), 210.0, 6.0) << zooms[0].dump();
  c.Close();
  EXPECT_TRUE(daemon.Stop()) << daemon.log();
  std::filesystem::remove_all(dir);
}

// The stream drops in the middle of a recalibration: status says so in device_error while it
// lasts; the server comes back at once, the source reconnects within the grab timeout and the job
// finishes.
TEST(IpCamera, AStreamThatDropsDuringAJobShowsInStatus) {
  sim_ip::SimulatedHead head;
  sim_ip::RtspSimOptions ro;
  ro.camera.image_size = {480, 360};
  ro.camera.focal_wide_px = 600.0;
  ro.camera.cx = 240.0;
  ro.camera.cy = 180.0;
  ro.fps = 10;
  auto pose = [&head] {
    const auto st = head.State();
    return drivers::TruePose{st.pan_deg, st.tilt_deg, st.zoom};
  };
  auto stream = std::make_unique<sim_ip::RtspSimServer>(pose, ro);
  ASSERT_TRUE(stream->Start());
  sim_ip::OnvifSimServer onvif(head);
  onvif.SetStreamUri(stream->url());
  ASSERT_TRUE(onvif.Start());
  const std::string dir = MakeTempDir("ptzcald-ip-drop-");
  DaemonProcess daemon(dir, "[ptz]\ndriver = \"onvif\"\nurl = \"" + onvif.device_url() +
                                "\"\nusername = \"admin\"\npassword = \"secret\"\n"
                                "pan_range_deg = [-170.0, 170.0]\ntilt_range_deg = [-30.0, 90.0]\n\n[frames]\nsource = \"rtsp\"\nurl = \"" +
                                stream->url() + "\"\ngrab_timeout_ms = 4000\n");
  ASSERT_TRUE(daemon.Start()) << daemon.log();
  JsonClient c, watcher;
  ASSERT_TRUE(c.Connect(daemon.socket_path()));
  ASSERT_TRUE(watcher.Connect(daemon.socket_path()));
  auto r = c.Call({{"command", "recalibrate"}, {"zooms", {0.0}}});
  ASSERT_TRUE(r && (*r)["class"] == "REPLY") << (r ? r->dump() : "");
  // Frames flow once the job has grabbed its first one.
  for (int i = 0; i < 100; ++i) {
    auto e = c.Next(30000);
    ASSERT_TRUE(e) << daemon.log();
    if ((*e)["class"] == "PROGRESS" && (*e)["stage"] == "capture" && e->value("step", 0) >= 2) break;
  }
  const uint16_t port = stream->port();
  stream->Stop();
  std::string shown;
  for (int i = 0; i < 100 && shown.find("frames: rtsp stream") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    auto st = watcher.Call({{"command", "status"}});
    ASSERT_TRUE(st) << daemon.log();
    shown = (*st)["device_error"].get<std::string>();
  }
  EXPECT_NE(shown.find("frames: rtsp stream"), std::string::npos) << shown << "\n" << daemon.log();
  EXPECT_NE(shown.find("reconnecting"), std::string::npos) << shown;
  std::printf("status.device_error while the stream is down: %s\n", shown.c_str());
  ro.port = port;
  stream = std::make_unique<sim_ip::RtspSimServer>(pose, ro);
  ASSERT_TRUE(stream->Start());
  // The job ends one way or the other; the daemon answers throughout.
  for (;;) {
    auto e = c.Next(240000);
    ASSERT_TRUE(e) << daemon.log();
    if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
      std::printf("the job: %s\n", e->dump().c_str());
      // The stream came back within the grab timeout: the job went on and finished.
      EXPECT_EQ((*e)["state"], "done") << e->dump() << "\n" << daemon.log();
      break;
    }
  }
  c.Close();
  watcher.Close();
  EXPECT_TRUE(daemon.Stop()) << daemon.log();
  std::filesystem::remove_all(dir);
}

// A daemon whose frames do not come over RTSP never maps GStreamer.
TEST(IpCamera, GstreamerIsLoadedOnlyForRtspFrames) {
  const std::string dir = MakeTempDir("ptzcald-nogst-");
  DaemonProcess daemon(dir);
  ASSERT_TRUE(daemon.Start()) << daemon.log();
  JsonClient c;
  ASSERT_TRUE(c.Connect(daemon.socket_path()));
  ASSERT_TRUE(c.Call({{"command", "status"}}));
  EXPECT_FALSE(MapsGstreamer(daemon.pid()));
  c.Close();
  EXPECT_TRUE(daemon.Stop()) << daemon.log();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace ptzcal::testing
