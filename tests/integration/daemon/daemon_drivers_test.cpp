// ptzcald started through its configuration file with each driver's documented [ptz] keys: the
// example of docs/config.md for that driver, verbatim but for the device path of a serial head
// (the pty of a simulated camera this test runs), the address of a VISCA-over-IP camera and the
// device service and password file of an ONVIF camera (tools/onvif_sim, in this process). The
// CAN and V4L2 heads run on the fakes of tests/support (ptzcald_fakes, the real daemon on fake
// system calls), which also serve the /dev/video0 frames of every example. Each daemon must open
// its head and frames without a device error and move the head where it was asked. Absent devices
// (a missing tty, CAN interface can7, a video node) must leave the daemon running, reporting them
// in status.device_error.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "drivers/sim/sim_pelco_d.h"
#include "drivers/sim/sim_visca.h"
#include "tests/integration/daemon/daemon_fixture.h"
#include "tools/onvif_sim/onvif_sim_server.h"

namespace ptzcal::testing {
namespace {

using nlohmann::json;

std::string DocExample(const std::string& driver) {
  std::ifstream f(std::string(PTZCAL_SOURCE_DIR) + "/docs/config.md");
  std::stringstream s;
  s << f.rdbuf();
  const std::string doc = s.str();
  size_t pos = 0;
  while ((pos = doc.find("```toml\n", pos)) != std::string::npos) {
    pos += 8;
    const size_t end = doc.find("```", pos);
    const std::string block = doc.substr(pos, end - pos);
    if (block.find("driver = \"" + driver + "\"\n") != std::string::npos && block.find("simulate") == std::string::npos)
      return block;
    pos = end;
  }
  return "";
}

// A TOML string (built with append(): GCC 12 warns falsely, -Wrestrict PR 105329, on "\"" + s).
std::string Quoted(const std::string& s) {
  std::string q = "\"";
  q.append(s);
  q.push_back('"');
  return q;
}

// Replaces `key = ...` in the [ptz] section of `toml`.
std::string SetPtzKey(const std::string& toml, const std::string& key, const std::string& value) {
  std::istringstream in(toml);
  std::string line, out, section;
  bool replaced = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '[') section = line;
    if (section == "[ptz]" && line.rfind(key + " = ", 0) == 0) {
      line = key + " = " + value;
      replaced = true;
    }
    out += line + "\n";
  }
  EXPECT_TRUE(replaced) << "the example has no ptz." << key << ":\n" << toml;
  return out;
}

class DaemonDriverTest : public ::testing::TestWithParam<std::string> {
 protected:
  void TearDown() override {
    if (daemon_) daemon_->Stop();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }

  void Start(const std::string& toml) {
    dir_ = MakeTempDir("ptzcal-drivers-");
    daemon_ = std::make_unique<DaemonProcess>(dir_, toml, PtzcaldFakesPath());
    ASSERT_TRUE(daemon_->Start()) << toml << "\n" << daemon_->log();
    ASSERT_TRUE(client_.Connect(daemon_->socket_path()));
  }

  std::string dir_;
  std::unique_ptr<DaemonProcess> daemon_;
  JsonClient client_;
};

TEST_P(DaemonDriverTest, StartsWithTheDocumentedKeysAndMovesTheHead) {
  const std::string driver = GetParam();
  std::string toml = DocExample(driver);
  ASSERT_FALSE(toml.empty()) << "docs/config.md has no example for driver " << driver;
  std::unique_ptr<drivers::sim::SimDevice> serial_camera;
  std::unique_ptr<drivers::sim::SimViscaIpCamera> ip_camera;
  if (driver == "pelco-d") serial_camera = std::make_unique<drivers::sim::SimPelcoDDome>();
  if (driver == "visca") serial_camera = std::make_unique<drivers::sim::SimViscaCamera>();
  if (serial_camera) {
    ASSERT_TRUE(serial_camera->Start());
    toml = SetPtzKey(toml, "device", Quoted(serial_camera->device_path()));
  }
  if (driver == "visca-ip") {
    drivers::sim::SimViscaOptions o;
    o.model = *drivers::visca::FindViscaModel("ptzoptics");  // the example's model
    ip_camera = std::make_unique<drivers::sim::SimViscaIpCamera>(o);
    ASSERT_TRUE(ip_camera->Start());
    toml = SetPtzKey(toml, "host", "\"127.0.0.1\"");
    toml = SetPtzKey(toml, "port", std::to_string(ip_camera->port()));
  }
  sim_ip::SimulatedHead onvif_head;
  std::unique_ptr<sim_ip::OnvifSimServer> onvif_camera;
  std::string password_dir;
  if (driver == "onvif") {
    sim_ip::OnvifSimOptions o;
    o.username = "ptzcal";  // the example's
    o.password = "example-password";
    onvif_camera = std::make_unique<sim_ip::OnvifSimServer>(onvif_head, o);
    ASSERT_TRUE(onvif_camera->Start());
    password_dir = MakeTempDir("ptzcal-onvif-");
    const std::string password_file = password_dir + "/onvif.password";
    std::ofstream(password_file) << o.password << "\n";
    std::filesystem::permissions(password_file, std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
    toml = SetPtzKey(toml, "url", Quoted(onvif_camera->device_url()));
    toml = SetPtzKey(toml, "password_file", Quoted(password_file));
  }
  Start(toml);

  auto moved = client_.Call({{"command", "move"}, {"pan_deg", 12.0}, {"tilt_deg", 5.0}, {"wait", true}}, 60000);
  ASSERT_TRUE(moved) << daemon_->log();
  ASSERT_EQ((*moved)["class"], "REPLY") << moved->dump() << "\n" << daemon_->log();
  auto p = client_.Call({{"command", "position"}});
  ASSERT_TRUE(p && (*p)["class"] == "REPLY") << (p ? p->dump() : "no reply");
  EXPECT_NEAR((*p)["pan_deg"].get<double>(), 12.0, 0.05) << p->dump();
  EXPECT_NEAR((*p)["tilt_deg"].get<double>(), 5.0, 0.05) << p->dump();

  auto s = client_.Call({{"command", "status"}});
  ASSERT_TRUE(s && (*s)["class"] == "REPLY");
  EXPECT_EQ((*s)["device_error"], "") << s->dump();
  const std::string name = (*s)["ptz"].get<std::string>();
  const std::string stem = driver == "pelco-d" ? "pelco" : driver == "visca-ip" ? "visca" : driver;
  EXPECT_NE(name.find(stem), std::string::npos) << name;
  if (onvif_camera) {
    EXPECT_NEAR(onvif_head.State().pan_deg, 12.0, 1e-6) << "the simulated head itself";
    EXPECT_NEAR(onvif_head.State().tilt_deg, 5.0, 1e-6);
    EXPECT_TRUE(onvif_camera->violations().empty()) << onvif_camera->violations().front();
    daemon_->Stop();
    daemon_.reset();
    onvif_camera->Stop();
    std::filesystem::remove_all(password_dir);
  }
}

INSTANTIATE_TEST_SUITE_P(Drivers, DaemonDriverTest,
                         ::testing::Values("mock", "pelco-d", "visca", "visca-ip", "uvc", "cia402", "onvif"),
                         [](const ::testing::TestParamInfo<std::string>& i) {
                           std::string n = i.param;
                           for (char& c : n)
                             if (c == '-') c = '_';
                           return n;
                         });

// The ONVIF path's failures through the daemon: soft limits refuse before anything is sent, a
// stalled camera and a SOAP fault are device-errors within the driver's timeout_ms, and a wrong
// password is reported as an authentication failure in status.device_error.
TEST(DaemonOnvif, LimitsStallsFaultsAndAWrongPassword) {
  sim_ip::SimulatedHead head;
  sim_ip::OnvifSimServer camera(head);
  ASSERT_TRUE(camera.Start());
  const std::string dir = MakeTempDir("ptzcal-onvif-");
  auto config = [&](const std::string& password) {
    return "[ptz]\ndriver = \"onvif\"\nurl = " + Quoted(camera.device_url()) +
           "\nusername = \"admin\"\npassword = " + Quoted(password) +
           "\ntimeout_ms = 300\npan_range_deg = [-170, 170]\ntilt_range_deg = [-30, 90]\n"
           "[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n[limits]\npan_min_deg = -40.0\n"
           "pan_max_deg = 40.0\n";
  };
  std::filesystem::create_directories(dir + "/ok");
  std::filesystem::create_directories(dir + "/bad");
  {
    DaemonProcess daemon(dir + "/ok", config("secret"), PtzcaldFakesPath());
    ASSERT_TRUE(daemon.Start()) << daemon.log();
    JsonClient client;
    ASSERT_TRUE(client.Connect(daemon.socket_path()));
    auto moved = client.Call({{"command", "move"}, {"pan_deg", 20.0}, {"tilt_deg", 0.0}, {"wait", true}}, 30000);
    ASSERT_TRUE(moved && (*moved)["class"] == "REPLY") << (moved ? moved->dump() : "") << daemon.log();
    EXPECT_NEAR(head.State().pan_deg, 20.0, 1e-6);

    camera.ClearLog();
    auto refused = client.Call({{"command", "move"}, {"pan_deg", 45.0}, {"tilt_deg", 0.0}});
    ASSERT_TRUE(refused);
    EXPECT_EQ((*refused)["code"], "out-of-limits") << refused->dump();
    for (const auto& r : camera.requests()) EXPECT_NE(r.action, "AbsoluteMove") << "a refused move reached the camera";

    sim_ip::OnvifSimFaults stall;
    stall.stall_next = 1;
    stall.stall_ms = 10000;
    camera.SetFaults(stall);
    const auto t0 = std::chrono::steady_clock::now();
    auto stalled = client.Call({{"command", "move"}, {"pan_deg", 10.0}, {"tilt_deg", 0.0}}, 20000);
    const auto took = std::chrono::steady_clock::now() - t0;
    ASSERT_TRUE(stalled);
    EXPECT_EQ((*stalled)["code"], "device-error") << stalled->dump();
    EXPECT_LT(took, std::chrono::milliseconds(3000));

    sim_ip::OnvifSimFaults fault;
    fault.soap_fault_next = 1;
    fault.fault_reason = "the head is parked";
    camera.SetFaults(fault);
    auto faulted = client.Call({{"command", "move"}, {"pan_deg", 10.0}, {"tilt_deg", 0.0}}, 20000);
    ASSERT_TRUE(faulted);
    EXPECT_EQ((*faulted)["code"], "device-error") << faulted->dump();
    EXPECT_NE((*faulted)["message"].get<std::string>().find("the head is parked"), std::string::npos)
        << faulted->dump();
    EXPECT_TRUE(daemon.Stop()) << daemon.log();
  }
  {
    DaemonProcess daemon(dir + "/bad", config("wrong"), PtzcaldFakesPath());
    ASSERT_TRUE(daemon.Start()) << daemon.log();
    JsonClient client;
    ASSERT_TRUE(client.Connect(daemon.socket_path()));
    std::string error;
    for (int i = 0; i < 200 && error.empty(); ++i) {
      auto s = client.Call({{"command", "status"}});
      ASSERT_TRUE(s && (*s)["class"] == "REPLY");
      error = (*s)["device_error"].get<std::string>();
      if (error.empty()) usleep(25000);
    }
    EXPECT_NE(error.find("authentication failed"), std::string::npos) << error;
    EXPECT_TRUE(daemon.Stop()) << daemon.log();
  }
  EXPECT_TRUE(camera.violations().empty()) << camera.violations().front();
  camera.Stop();
  std::filesystem::remove_all(dir);
}

struct Absent {
  const char* name;
  const char* toml;
  const char* mentioned;  // what status.device_error must name
};

class DaemonAbsentDeviceTest : public ::testing::TestWithParam<Absent> {};

TEST_P(DaemonAbsentDeviceTest, StartsAndReportsTheAbsentDevice) {
  const std::string dir = MakeTempDir("ptzcal-absent-");
  {
    DaemonProcess daemon(dir, GetParam().toml, PtzcaldFakesPath());
    ASSERT_TRUE(daemon.Start()) << daemon.log();
    JsonClient client;
    ASSERT_TRUE(client.Connect(daemon.socket_path()));
    std::string error;
    for (int i = 0; i < 200 && error.empty(); ++i) {  // the devices are opened on the device thread
      auto s = client.Call({{"command", "status"}});
      ASSERT_TRUE(s && (*s)["class"] == "REPLY");
      error = (*s)["device_error"].get<std::string>();
      if (error.empty()) usleep(25000);
    }
    EXPECT_NE(error.find(GetParam().mentioned), std::string::npos) << error;
    EXPECT_TRUE(daemon.Stop()) << daemon.log();
  }
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(
    Devices, DaemonAbsentDeviceTest,
    ::testing::Values(
        Absent{"tty", "[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyPTZCAL_NONE\"\n[frames]\nsource = \"v4l2\"\n"
                      "device = \"/dev/video0\"\n",
               "/dev/ttyPTZCAL_NONE"},
        Absent{"can7", "[ptz]\ndriver = \"cia402\"\ncan_interface = \"can7\"\npan_node = 5\ntilt_node = 6\n"
                       "pan_counts_per_deg = 1000\ntilt_counts_per_deg = 1000\n[frames]\nsource = \"v4l2\"\n"
                       "device = \"/dev/video0\"\n",
               "can7"},
        Absent{"video", "[ptz]\ndriver = \"uvc\"\ndevice = \"/dev/video5\"\n[frames]\nsource = \"v4l2\"\n"
                        "device = \"/dev/video5\"\n",
               "/dev/video5"},
        // Nothing listens on port 1: the connection is refused.
        Absent{"onvif", "[ptz]\ndriver = \"onvif\"\nurl = \"http://127.0.0.1:1/onvif/device_service\"\n"
                        "pan_range_deg = [-170, 170]\ntilt_range_deg = [-30, 90]\n[frames]\nsource = \"v4l2\"\n"
                        "device = \"/dev/video0\"\n",
               "http://127.0.0.1:1/onvif/device_service"}),
    [](const ::testing::TestParamInfo<Absent>& i) { return std::string(i.param.name); });

// --check-config of the real binary: the documented examples pass; each refusal exits non-zero
// and names the TOML key (the in-process cases are in tests/unit/daemon_core).
int CheckConfig(const std::string& toml, std::string* out) {
  const std::string dir = MakeTempDir("ptzcal-check-");
  const std::string path = dir + "/ptzcald.toml";
  std::ofstream(path) << toml;
  const std::string cmd = PtzcaldPath() + " --check-config --config " + path + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  char buf[4096];
  out->clear();
  while (p && fgets(buf, sizeof buf, p)) *out += buf;
  const int status = p ? pclose(p) : -1;
  std::filesystem::remove_all(dir);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(DaemonCheckConfig, PassesTheDocumentedExamples) {
  for (const char* driver : {"mock", "pelco-d", "visca", "visca-ip", "uvc", "cia402", "onvif"}) {
    std::string out;
    EXPECT_EQ(CheckConfig(DocExample(driver), &out), 0) << driver << ": " << out;
    EXPECT_NE(out.find("configuration ok"), std::string::npos) << out;
  }
}

TEST(DaemonCheckConfig, RefusesNamingTheKey) {
  const std::pair<const char*, const char*> cases[] = {
      {"[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\nbaud = \"abc\"\n[frames]\nsource = \"v4l2\"\n"
       "device = \"/dev/video0\"\n",
       "ptz.baud: expected an integer, got string"},
      {"[ptz]\ndriver = \"pelco-d\"\ndevice = \"/dev/ttyUSB0\"\n", "frames.source:"},
      {"[ptz]\ndriver = \"cia402\"\ncan_interface = \"can0\"\npan_node = 500\ntilt_node = 6\npan_counts_per_deg = 1\n"
       "tilt_counts_per_deg = 1\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.pan_node: must be in 1..127, got 500"},
      {"[ptz]\ndriver = \"uvc\"\ndevice = \"/dev/video0\"\nspeed = 3\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.speed: not an option of driver 'uvc'"},
      {"[ptz]\ndriver = \"visca-ip\"\n[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
       "ptz.host: required for driver 'visca-ip'"},
  };
  for (const auto& [toml, message] : cases) {
    std::string out;
    EXPECT_NE(CheckConfig(toml, &out), 0) << toml;
    EXPECT_NE(out.find(message), std::string::npos) << out;
    EXPECT_EQ(out.find("--"), std::string::npos) << out;
  }
}

}  // namespace
}  // namespace ptzcal::testing
