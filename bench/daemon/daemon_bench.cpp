// ptzcald benchmarks (issue 7): the `status` round trip (p50, p99 over 10,000 requests), the
// daemon's idle CPU and RSS, and the wall time of a recalibration on the mock camera. A harness
// that prints a table; it runs the real binaries (build them first: ptzcald).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/integration/daemon/daemon_fixture.h"

namespace {

using ptzcal::testing::DaemonProcess;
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

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(p * (v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  const bool skip_recalibration = argc > 1 && std::string(argv[1]) == "--no-recalibration";
  const std::string dir = ptzcal::testing::MakeTempDir("ptzcald-bench-");
  DaemonProcess d(dir, "[monitor]\nenabled = false\n");
  if (!d.Start()) {
    std::fprintf(stderr, "ptzcald did not start:\n%s\n", d.log().c_str());
    return 1;
  }
  JsonClient c;
  if (!c.Connect(d.socket_path())) return 1;

  // Round trips.
  for (int i = 0; i < 200; ++i) c.Call({{"command", "status"}});  // warm-up
  std::vector<double> us;
  us.reserve(10000);
  for (int i = 0; i < 10000; ++i) {
    const auto t0 = Clock::now();
    auto r = c.Call({{"command", "status"}});
    const auto t1 = Clock::now();
    if (!r) {
      std::fprintf(stderr, "no reply at request %d\n", i);
      return 1;
    }
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }

  // Idle: no client request for 5 s.
  const double cpu0 = CpuSeconds(d.pid());
  const auto i0 = Clock::now();
  sleep(5);
  const double idle_cpu = (CpuSeconds(d.pid()) - cpu0) / std::chrono::duration<double>(Clock::now() - i0).count();
  const long rss_kb = d.RssKb();

  double recal_s = -1.0;
  if (!skip_recalibration) {
    const auto r0 = Clock::now();
    auto r = c.Call({{"command", "recalibrate"}, {"zooms", {0.0}}});
    if (r && (*r)["class"] == "REPLY") {
      for (;;) {
        auto e = c.Next(600000);
        if (!e) break;
        if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
          if ((*e)["state"] == "done") recal_s = std::chrono::duration<double>(Clock::now() - r0).count();
          break;
        }
      }
    }
  }
  d.Stop();
  std::filesystem::remove_all(dir);

  std::printf("ptzcald on the mock camera (640x480, 9 poses per zoom)\n");
  std::printf("%-44s %12s\n", "measure", "value");
  std::printf("%-44s %9.1f us\n", "status round trip p50 (10,000 requests)", Percentile(us, 0.50));
  std::printf("%-44s %9.1f us\n", "status round trip p99", Percentile(us, 0.99));
  std::printf("%-44s %10.3f %%\n", "idle CPU (5 s, no requests)", 100.0 * idle_cpu);
  std::printf("%-44s %9.1f MB\n", "RSS after the round trips", rss_kb / 1024.0);
  if (recal_s >= 0) std::printf("%-44s %10.2f s\n", "recalibration wall time (one zoom setting)", recal_s);
  else if (!skip_recalibration) std::printf("%-44s %12s\n", "recalibration wall time", "failed");
  return 0;
}
