// The metrics of the real ptzcald on the mock: the `metrics` command's reply, `ptzctl metrics`,
// and the [telemetry] textfile, each parsed with a reader written from the Prometheus text
// format's specification (tests/support/prometheus_text.h), and checked with promtool when it is
// installed. Every metric of docs/telemetry.md must be there with its type, and the counters must
// move with what the test does to the daemon.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include "tests/integration/daemon/daemon_fixture.h"
#include "tests/support/prometheus_text.h"

namespace ptzcal::testing {
namespace {

const std::map<std::string, std::string> kMetricTypes = {
    {"ptzcal_calibration_age_seconds", "gauge"}, {"ptzcal_focal_px", "gauge"},
    {"ptzcal_focal_stddev_px", "gauge"},         {"ptzcal_drift_px", "gauge"},
    {"ptzcal_recalibrations_total", "counter"},  {"ptzcal_device_errors_total", "counter"},
    {"ptzcal_protocol_errors_total", "counter"}, {"ptzcal_clients", "gauge"},
    {"ptzcal_loop_latency_seconds", "histogram"}};

void ExpectEveryMetric(const PromExposition& e) {
  for (const auto& [name, type] : kMetricTypes) {
    ASSERT_TRUE(e.families.count(name)) << name;
    EXPECT_EQ(e.families.at(name).type, type) << name;
  }
}

double Value(const PromExposition& e, const std::string& name, const std::map<std::string, std::string>& labels = {}) {
  const PromSample* s = e.Find(name, labels);
  return s ? s->value : -1.0;
}

#ifdef PTZCAL_PROMTOOL
void ExpectPromtoolAccepts(const std::string& text) {
  char path[] = "/tmp/ptzcal-metrics-XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << text;
  const std::string cmd = std::string(PTZCAL_PROMTOOL) + " check metrics < " + path + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (fgets(buf, sizeof buf, p)) out += buf;
  EXPECT_EQ(pclose(p), 0) << out;
  unlink(path);
}
#else
void ExpectPromtoolAccepts(const std::string&) {}
#endif

TEST(DaemonMetrics, TheCommandAndPtzctlServeTheExposition) {
  const std::string dir = MakeTempDir("ptzcal-metrics");
  DaemonProcess d(dir);
  ASSERT_TRUE(d.Start()) << d.log();
  JsonClient c;
  ASSERT_TRUE(c.Connect(d.socket_path()));
  EXPECT_EQ(c.greeting().value("proto_minor", -1), 2);
  // Two protocol errors the metrics must count: a bad argument and an unknown command.
  auto bad = c.Call({{"command", "move"}, {"pan_deg", "left"}});
  ASSERT_TRUE(bad);
  ASSERT_EQ(bad->value("code", ""), "bad-argument");
  auto unknown = c.Call({{"command", "fly"}});
  ASSERT_TRUE(unknown);
  ASSERT_EQ(unknown->value("code", ""), "unknown-command");

  auto r = c.Call({{"command", "metrics"}});
  ASSERT_TRUE(r);
  ASSERT_EQ(r->value("class", ""), "REPLY") << r->dump();
  EXPECT_EQ(r->value("format", ""), "prometheus-text");
  const std::string text = r->value("content", "");
  auto e = ParsePrometheusText(text);
  ASSERT_TRUE(e) << e.error() << "\n" << text;
  ExpectEveryMetric(*e);
  EXPECT_EQ(Value(*e, "ptzcal_protocol_errors_total", {{"code", "bad-argument"}}), 1.0);
  EXPECT_EQ(Value(*e, "ptzcal_protocol_errors_total", {{"code", "unknown-command"}}), 1.0);
  EXPECT_EQ(Value(*e, "ptzcal_protocol_errors_total", {{"code", "out-of-limits"}}), 0.0);
  EXPECT_EQ(Value(*e, "ptzcal_clients"), 1.0);
  EXPECT_EQ(Value(*e, "ptzcal_recalibrations_total", {{"outcome", "done"}}), 0.0);
  // Not calibrated yet: no age, no focal length, rather than invented numbers.
  EXPECT_TRUE(e->families.at("ptzcal_calibration_age_seconds").samples.empty());
  EXPECT_TRUE(e->families.at("ptzcal_focal_px").samples.empty());
  // The loop has woken for every request so far.
  EXPECT_GE(Value(*e, "ptzcal_loop_latency_seconds_count"), 3.0);
  ExpectPromtoolAccepts(text);

  // ptzctl metrics prints the content itself (a second client: 2 connected while it asks).
  std::string out;
  ASSERT_EQ(RunPtzctl(d.socket_path(), {"metrics"}, &out), 0) << out;
  auto e2 = ParsePrometheusText(out);
  ASSERT_TRUE(e2) << e2.error() << "\n" << out;
  ExpectEveryMetric(*e2);
  EXPECT_EQ(Value(*e2, "ptzcal_clients"), 2.0);
  EXPECT_TRUE(d.Stop());
}

TEST(DaemonMetrics, TheTextfileIsWrittenEveryIntervalAndParses) {
  const std::string dir = MakeTempDir("ptzcal-textfile");
  const std::string textfile = dir + "/ptzcal.prom";
  DaemonProcess d(dir, "[telemetry]\ntextfile = \"" + textfile + "\"\ninterval_s = 1\n");
  ASSERT_TRUE(d.Start()) << d.log();
  // Written at start, then every second: wait (bounded) for a second version of the file.
  struct stat first {};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (stat(textfile.c_str(), &first) != 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(stat(textfile.c_str(), &first), 0) << "no textfile: " << d.log();
  struct stat again = first;
  while (again.st_ino == first.st_ino && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (stat(textfile.c_str(), &again) != 0) again = first;
  }
  // A rename replaces the file, so a new version is a new inode.
  EXPECT_NE(again.st_ino, first.st_ino) << "the textfile was not rewritten within the deadline";
  std::ifstream in(textfile);
  std::stringstream ss;
  ss << in.rdbuf();
  auto e = ParsePrometheusText(ss.str());
  ASSERT_TRUE(e) << e.error() << "\n" << ss.str();
  ExpectEveryMetric(*e);
  ExpectPromtoolAccepts(ss.str());
  // No temporary file ("ptzcal.prom.tmp.XXXXXX") is left beside it once the daemon stopped.
  EXPECT_TRUE(d.Stop());
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(entry.path().filename().string().find("ptzcal.prom.tmp"), std::string::npos) << entry.path();
}

}  // namespace
}  // namespace ptzcal::testing
