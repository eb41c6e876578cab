// A recalibration's wall time beside the head's pure motion time through the same plan, for 1 and
// 8 zoom settings on the mock camera; target: wall time at most 1.2x the motion time. The job
// measures the motion itself (command to idle of every move it makes, pre-positions included:
// what the head would take to run the plan with nothing else to do) and reports it with the rest
// of its time (settling, grabbing, the bootstrap's measurements, the solves) in its final JOB
// event. A harness that prints a table; build ptzcald first.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "tests/integration/daemon/daemon_fixture.h"

namespace {

using nlohmann::json;
using ptzcal::testing::DaemonProcess;
using ptzcal::testing::JsonClient;

struct Run {
  bool ok = false;
  std::string error;
  json timing;
  double client_wall_s = 0;
};

bool g_print_events = false;

Run Recalibrate(JsonClient& c, const std::vector<double>& zooms) {
  Run run;
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Call({{"command", "recalibrate"}, {"zooms", zooms}});
  if (!r || (*r)["class"] != "REPLY") {
    run.error = r ? r->dump() : "no reply";
    return run;
  }
  for (;;) {
    auto e = c.Next(1800000);
    if (!e) {
      run.error = "no JOB event within 30 min";
      return run;
    }
    if (g_print_events) std::printf("  %s\n", e->dump().c_str());
    if ((*e)["class"] == "JOB" && (*e)["state"] != "running") {
      run.client_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      run.ok = (*e)["state"] == "done";
      run.error = e->value("error", "");
      run.timing = e->value("timing", json::object());
      return run;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  bool one_only = false, print_log = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--one") {
      one_only = true;
    } else if (a == "--log") {
      print_log = true;
    } else if (a == "--events") {
      g_print_events = true;
    } else {
      std::fprintf(stderr, "usage: %s [--one] [--log] [--events]\n  --one     only the 1-setting case\n  --log     print the daemon's log\n  --events  print the job's events\n",
                   argv[0]);
      return 2;
    }
  }
  const std::string dir = ptzcal::testing::MakeTempDir("ptzcald-recal-bench-");
  DaemonProcess d(dir, "[monitor]\nenabled = false\n");
  if (!d.Start()) {
    std::fprintf(stderr, "ptzcald did not start:\n%s\n", d.log().c_str());
    return 1;
  }
  JsonClient c;
  if (!c.Connect(d.socket_path())) return 1;
  std::vector<double> eight;
  for (int i = 0; i < 8; ++i) eight.push_back(i / 7.0);
  const std::vector<std::pair<const char*, std::vector<double>>> cases = {{"1 zoom setting", {0.0}}, {"8 zoom settings", eight}};

  double load[3] = {0, 0, 0};
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = load[1] = load[2] = 0;
    std::fclose(f);
  }
  std::printf("recalibration on the mock camera (640x480, 9 poses per zoom, default [recalibration]); load %.2f %.2f %.2f\n",
              load[0], load[1], load[2]);
  std::printf("ratio: wall / motion (target <= 1.2x); /head: wall / (motion + settle)\n");
  std::printf("%-16s %7s %8s %8s %7s %7s %7s %9s %8s %8s %8s\n", "case", "wall s", "motion s", "settle s", "ratio",
              "/head", "grab s", "measure s", "feat w s", "solve s", "solve w s");
  bool all_ok = true;
  for (const auto& [name, zooms] : cases) {
    if (one_only && zooms.size() > 1) continue;
    const Run r = Recalibrate(c, zooms);
    if (!r.ok) {
      std::printf("%-16s failed: %s\n", name, r.error.c_str());
      all_ok = false;
      continue;
    }
    auto t = [&](const char* key) { return r.timing.value(key, 0.0); };
    const double wall = r.timing.value("wall_s", r.client_wall_s);
    const double motion = t("motion_s"), settle = t("settle_s");
    std::printf("%-16s %7.1f %8.1f %8.1f %6.2fx %6.2fx %7.1f %9.1f %8.1f %8.1f %9.1f\n", name, wall, motion, settle,
                motion > 0 ? wall / motion : 0.0, motion + settle > 0 ? wall / (motion + settle) : 0.0, t("grab_s"),
                t("measure_s"), t("features_wait_s"), t("solve_s"), t("solve_wait_s"));
  }
  d.Stop();
  if (print_log) std::printf("%s\n", d.log().c_str());
  std::filesystem::remove_all(dir);
  return all_ok ? 0 : 1;
}
