// ptzcald's footprint and speed, on the real binaries: how soon it is READY after exec (the
// sd_notify message, read from a NOTIFY_SOCKET of our own), its idle RSS and CPU, the `status`
// round trip (p50, p99 over 10,000 requests), and a recalibration's wall time and peak RSS on the
// mock camera at 640x480. Two configurations:
//   mock       the default: the mock head and its synthetic camera
//   real       a real driver (Pelco-D, on the built-in simulated dome on a pty) and the V4L2 frame
//              source on the fake V4L2 device linked into ptzcald_v4l2_fake (this folder)
// A harness that prints a table beside the targets; building daemon_bench builds both daemons.
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/integration/daemon/daemon_fixture.h"

namespace {

using ptzcal::testing::JsonClient;
using Clock = std::chrono::steady_clock;

// utime + stime of a process, in seconds (/proc/PID/stat fields 14 and 15).
double CpuSeconds(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  std::istringstream rest(s.substr(close + 2));
  std::string field;
  long utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stol(field);
    if (i == 15) stime = std::stol(field);
  }
  return static_cast<double>(utime + stime) / sysconf(_SC_CLK_TCK);
}

// A field of /proc/PID/status in kB (VmRSS, VmHWM).
long StatusKb(pid_t pid, const char* key) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0) return std::stol(line.substr(std::strlen(key) + 1));
  return -1;
}

// The mapped shared objects of a process (/proc/PID/maps), and how many of them match `part`.
struct Mappings {
  int shared_objects = 0;
  int matching = 0;
};
Mappings SharedObjects(pid_t pid, const std::string& part) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/maps");
  std::vector<std::string> seen;
  std::string line;
  Mappings m;
  while (std::getline(f, line)) {
    const size_t slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    if (path.find(".so") == std::string::npos || std::find(seen.begin(), seen.end(), path) != seen.end()) continue;
    seen.push_back(path);
    ++m.shared_objects;
    if (path.find(part) != std::string::npos) ++m.matching;
  }
  return m;
}

std::string LoadAverage() {
  std::ifstream f("/proc/loadavg");
  std::string one, five, fifteen;
  f >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * (v.size() - 1))];
}

// One daemon, started as systemd would start it (Type=notify): READY is the sd_notify datagram.
class Daemon {
 public:
  Daemon(std::string binary, std::string dir, const std::string& extra_toml) : binary_(std::move(binary)), dir_(std::move(dir)) {
    socket_ = dir_ + "/ptzcald.sock";
    config_ = dir_ + "/ptzcald.toml";
    std::ofstream(config_) << "[daemon]\nsocket = \"" << socket_ << "\"\nstate_directory = \"" << dir_
                           << "/state\"\n" << extra_toml;
  }
  ~Daemon() {
    if (pid_ > 0) {
      kill(pid_, SIGTERM);
      waitpid(pid_, nullptr, 0);
    }
  }

  // Returns the milliseconds from fork/exec to READY=1, or a negative number.
  double Start() {
    const std::string notify = dir_ + "/notify";
    const int nfd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", notify.c_str());
    if (bind(nfd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) return -1;
    const auto t0 = Clock::now();
    pid_ = fork();
    if (pid_ == 0) {
      setenv("NOTIFY_SOCKET", notify.c_str(), 1);
      const std::string log = dir_ + "/ptzcald.log";
      if (!freopen(log.c_str(), "w", stderr)) _exit(126);
      execl(binary_.c_str(), "ptzcald", "--config", config_.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    double ready_ms = -1;
    char buf[512];
    while (ready_ms < 0) {
      pollfd p{nfd, POLLIN, 0};
      if (poll(&p, 1, 10000) <= 0) break;
      const ssize_t n = recv(nfd, buf, sizeof buf - 1, 0);
      if (n <= 0) break;
      buf[n] = 0;
      if (std::strstr(buf, "READY=1")) ready_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    }
    close(nfd);
    return ready_ms;
  }
  pid_t pid() const { return pid_; }
  const std::string& socket_path() const { return socket_; }
  std::string log() const {
    std::ifstream f(dir_ + "/ptzcald.log");
    return std::string(std::istreambuf_iterator<char>(f), {});
  }

 private:
  std::string binary_, dir_, socket_, config_;
  pid_t pid_ = -1;
};

struct Footprint {
  double ready_ms = -1;      // the median of the starts
  double ready_min_ms = -1;
  double idle_rss_mb = -1;
  double idle_anon_mb = -1, idle_file_mb = -1;  // RssAnon, RssFile
  int idle_shared_objects = -1;
  int idle_heavy_objects = -1;  // libopencv*, ptzcal_vision.so, ptzcal_mock_camera.so mapped at idle
  int recal_heavy_objects = -1;
  double idle_cpu_percent = -1;
  double p50_us = -1, p99_us = -1;
  double recal_s = -1, recal_peak_rss_mb = -1;
  bool ok = false;
};

int HeavyObjects(pid_t pid) {
  return SharedObjects(pid, "libopencv").matching + SharedObjects(pid, "ptzcal_vision.so").matching +
         SharedObjects(pid, "ptzcal_mock_camera.so").matching + SharedObjects(pid, "libceres").matching;
}

constexpr int kStarts = 7;  // READY is the median of this many starts (the machine may be shared)

Footprint Measure(const std::string& binary, const std::string& toml, bool round_trips, bool recalibrate) {
  Footprint f;
  const std::string dir = ptzcal::testing::MakeTempDir("ptzcald-bench-");
  std::vector<double> ready;
  for (int i = 0; i + 1 < kStarts; ++i) {
    const std::string sub = dir + "/start" + std::to_string(i);
    std::filesystem::create_directories(sub);
    Daemon d(binary, sub, toml);
    if (const double ms = d.Start(); ms >= 0) ready.push_back(ms);
  }
  {
    Daemon d(binary, dir, toml);
    const double last_ready_ms = d.Start();
    if (last_ready_ms >= 0) ready.push_back(last_ready_ms);
    if (!ready.empty()) {
      f.ready_ms = Percentile(ready, 0.5);
      f.ready_min_ms = *std::min_element(ready.begin(), ready.end());
    }
    JsonClient c;
    if (last_ready_ms < 0 || !c.Connect(d.socket_path())) {
      std::fprintf(stderr, "%s did not start:\n%s\n", binary.c_str(), d.log().c_str());
      std::filesystem::remove_all(dir);
      return f;
    }
    // What a client does first: status and position (the devices are open by then), then nothing.
    for (int i = 0; i < 20; ++i) c.Call({{"command", i % 2 ? "status" : "position"}});
    if (round_trips) {
      std::vector<double> us;
      for (int i = 0; i < 10000; ++i) {
        const auto t0 = Clock::now();
        if (!c.Call({{"command", "status"}})) break;
        us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
      }
      if (!us.empty()) {
        f.p50_us = Percentile(us, 0.50);
        f.p99_us = Percentile(us, 0.99);
      }
    }
    sleep(1);
    const double cpu0 = CpuSeconds(d.pid());
    const auto i0 = Clock::now();
    sleep(5);
    f.idle_cpu_percent = 100.0 * (CpuSeconds(d.pid()) - cpu0) / std::chrono::duration<double>(Clock::now() - i0).count();
    f.idle_rss_mb = StatusKb(d.pid(), "VmRSS:") / 1024.0;
    f.idle_anon_mb = StatusKb(d.pid(), "RssAnon:") / 1024.0;
    f.idle_file_mb = StatusKb(d.pid(), "RssFile:") / 1024.0;
    f.idle_shared_objects = SharedObjects(d.pid(), "").shared_objects;
    f.idle_heavy_objects = HeavyObjects(d.pid());
    if (recalibrate) {
      const auto r0 = Clock::now();
      auto r = c.Call({{"command", "recalibrate"}, {"zooms", {0.0}}});
      if (r && (*r)["class"] == "REPLY") {
        while (auto e = c.Next(600000)) {
          if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
            if ((*e)["state"] == "done") f.recal_s = std::chrono::duration<double>(Clock::now() - r0).count();
            else std::fprintf(stderr, "recalibration %s: %s\n", (*e).value("state", "").c_str(), (*e).value("error", "").c_str());
            break;
          }
        }
      }
      f.recal_peak_rss_mb = StatusKb(d.pid(), "VmHWM:") / 1024.0;
      f.recal_heavy_objects = HeavyObjects(d.pid());
    }
    f.ok = true;
  }
  std::filesystem::remove_all(dir);
  return f;
}

void Row(const char* what, double value, const char* unit, const char* target) {
  if (value < 0) std::printf("%-46s %12s   %s\n", what, "n/a", target);
  else std::printf("%-46s %9.1f %-3s %s\n", what, value, unit, target);
}

}  // namespace

int main(int argc, char** argv) {
  bool recalibrate = true;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]) == "--no-recalibration") recalibrate = false;
  const std::string bin = PTZCAL_BINARY_DIR;
  const std::string load_before = LoadAverage();
  const Footprint mock = Measure(bin + "/daemon/ptzcald/ptzcald", "", true, recalibrate);
  const Footprint real = Measure(bin + "/bench/daemon/ptzcald_v4l2_fake",
                                 "[ptz]\ndriver = \"pelco-d\"\nsimulate = \"pelco-d\"\n"
                                 "[frames]\nsource = \"v4l2\"\ndevice = \"/dev/video0\"\n",
                                 false, false);
  std::printf("ptzcald footprint (Release; idle = 5 s without requests after 20 status/position;\n"
              "READY = median (min) of %d starts; load average %s before, %s after)\n",
              kStarts, load_before.c_str(), LoadAverage().c_str());
  std::printf("%-46s %13s   %s\n", "measure", "value", "target");
  char text[128];
  auto ready = [&](const char* what, const Footprint& f) {
    std::snprintf(text, sizeof text, "<= 100 ms (min %.1f ms)", f.ready_min_ms);
    Row(what, f.ready_ms, "ms", text);
  };
  auto split = [&](const char* what, const Footprint& f) {
    std::snprintf(text, sizeof text, "anonymous %.1f MB, file-backed %.1f MB", f.idle_anon_mb, f.idle_file_mb);
    Row(what, f.idle_shared_objects, "", text);
    Row("  of them OpenCV, Ceres or a ptzcal module", f.idle_heavy_objects, "", "0 (loaded on first use)");
  };
  ready("real driver (Pelco-D on a pty, fake V4L2): READY", real);
  Row("real driver: idle RSS", real.idle_rss_mb, "MB", "<= 25 MB");
  split("real driver: shared objects mapped at idle", real);
  Row("real driver: idle CPU", real.idle_cpu_percent, "%", "0");
  ready("mock (640x480): READY after exec", mock);
  Row("mock: idle RSS", mock.idle_rss_mb, "MB", "<= 40 MB");
  split("mock: shared objects mapped at idle", mock);
  Row("mock: idle CPU", mock.idle_cpu_percent, "%", "0");
  Row("mock: status round trip p50 (10,000 requests)", mock.p50_us, "us", "");
  Row("mock: status round trip p99", mock.p99_us, "us", "");
  if (recalibrate) {
    Row("mock: recalibration wall time, one zoom", mock.recal_s, "s", "");
    Row("mock: peak RSS during the recalibration", mock.recal_peak_rss_mb, "MB", "(printed beside the idle RSS)");
    Row("mock: OpenCV/Ceres/module objects after it", mock.recal_heavy_objects, "", "> 0 (loaded by the job)");
  }
  return mock.ok && real.ok ? 0 : 1;
}
