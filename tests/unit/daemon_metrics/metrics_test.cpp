#include "daemon/ptzcald/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "tests/support/prometheus_text.h"

namespace ptzcal::daemon {
namespace {

using ptzcal::testing::ParsePrometheusText;

// A daemon that has calibrated two zoom settings, measured drift, failed once and seen errors.
DaemonMetrics BusyMetrics() {
  DaemonMetrics m;
  m.calibration_time_unix_s = 1000.0;
  m.focal_by_zoom_raw[0] = {712.25, 1.5};
  m.focal_by_zoom_raw[17056] = {2103.0625, std::nullopt};
  m.drift_px = 0.75;
  m.CountRecalibration("done");
  m.CountRecalibration("done");
  m.CountRecalibration("failed");
  m.CountDeviceError("timeout");
  m.CountProtocolError("bad-argument");
  m.CountProtocolError("bad-argument");
  m.CountProtocolError("out-of-limits");
  m.clients = 3;
  for (double s : {0.00005, 0.0003, 0.0003, 0.004, 0.2, 7.0}) m.loop_latency.Observe(s);
  return m;
}

TEST(DaemonMetrics, EveryMetricHasItsNameAndType) {
  const auto text = RenderPrometheusText(BusyMetrics(), 1090.0);
  auto parsed = ParsePrometheusText(text);
  ASSERT_TRUE(parsed) << parsed.error() << "\n" << text;
  const std::map<std::string, std::string> expected = {
      {"ptzcal_calibration_age_seconds", "gauge"}, {"ptzcal_focal_px", "gauge"},
      {"ptzcal_focal_stddev_px", "gauge"},         {"ptzcal_drift_px", "gauge"},
      {"ptzcal_recalibrations_total", "counter"},  {"ptzcal_device_errors_total", "counter"},
      {"ptzcal_protocol_errors_total", "counter"}, {"ptzcal_clients", "gauge"},
      {"ptzcal_loop_latency_seconds", "histogram"}};
  for (const auto& [name, type] : expected) {
    ASSERT_TRUE(parsed->families.count(name)) << name;
    EXPECT_EQ(parsed->families.at(name).type, type) << name;
    EXPECT_FALSE(parsed->families.at(name).help.empty()) << name;
  }
  EXPECT_EQ(parsed->families.size(), expected.size());
}

TEST(DaemonMetrics, ValuesAndLabelsReadBack) {
  auto parsed = ParsePrometheusText(RenderPrometheusText(BusyMetrics(), 1090.0));
  ASSERT_TRUE(parsed) << parsed.error();
  auto value = [&](const std::string& name, std::map<std::string, std::string> labels = {}) {
    const auto* s = parsed->Find(name, labels);
    EXPECT_NE(s, nullptr) << name;
    return s ? s->value : std::nan("");
  };
  EXPECT_EQ(value("ptzcal_calibration_age_seconds"), 90.0);
  EXPECT_EQ(value("ptzcal_focal_px", {{"zoom_raw", "0"}}), 712.25);
  EXPECT_EQ(value("ptzcal_focal_px", {{"zoom_raw", "17056"}}), 2103.0625);
  EXPECT_EQ(value("ptzcal_focal_stddev_px", {{"zoom_raw", "0"}}), 1.5);
  // No uncertainty for that setting: no sample, rather than a made-up 0.
  EXPECT_EQ(parsed->Find("ptzcal_focal_stddev_px", {{"zoom_raw", "17056"}}), nullptr);
  EXPECT_EQ(value("ptzcal_drift_px"), 0.75);
  EXPECT_EQ(value("ptzcal_recalibrations_total", {{"outcome", "done"}}), 2.0);
  EXPECT_EQ(value("ptzcal_recalibrations_total", {{"outcome", "failed"}}), 1.0);
  EXPECT_EQ(value("ptzcal_recalibrations_total", {{"outcome", "cancelled"}}), 0.0);
  EXPECT_EQ(value("ptzcal_device_errors_total", {{"kind", "timeout"}}), 1.0);
  EXPECT_EQ(value("ptzcal_protocol_errors_total", {{"code", "bad-argument"}}), 2.0);
  EXPECT_EQ(value("ptzcal_protocol_errors_total", {{"code", "out-of-limits"}}), 1.0);
  EXPECT_EQ(value("ptzcal_clients"), 3.0);
}

TEST(DaemonMetrics, LatencyHistogramIsCumulative) {
  auto parsed = ParsePrometheusText(RenderPrometheusText(BusyMetrics(), 1090.0));
  ASSERT_TRUE(parsed) << parsed.error();
  auto bucket = [&](const std::string& le) {
    const auto* s = parsed->Find("ptzcal_loop_latency_seconds_bucket", {{"le", le}});
    EXPECT_NE(s, nullptr) << le;
    return s ? s->value : -1.0;
  };
  // Observations 50 us, 300 us twice, 4 ms, 200 ms and 7 s (beyond the last bound).
  EXPECT_EQ(bucket("0.0001"), 1.0);
  EXPECT_EQ(bucket("0.00025"), 1.0);
  EXPECT_EQ(bucket("0.0005"), 3.0);
  EXPECT_EQ(bucket("0.005"), 4.0);
  EXPECT_EQ(bucket("0.1"), 4.0);
  EXPECT_EQ(bucket("0.5"), 5.0);
  EXPECT_EQ(bucket("2.5"), 5.0);
  EXPECT_EQ(bucket("+Inf"), 6.0);
  EXPECT_EQ(parsed->Find("ptzcal_loop_latency_seconds_count")->value, 6.0);
  EXPECT_NEAR(parsed->Find("ptzcal_loop_latency_seconds_sum")->value, 0.00005 + 0.0006 + 0.004 + 0.2 + 7.0,
              1e-12);
}

TEST(DaemonMetrics, AFreshDaemonHasFamiliesButNoInventedSamples) {
  DaemonMetrics m;
  auto parsed = ParsePrometheusText(RenderPrometheusText(m, 5.0));
  ASSERT_TRUE(parsed) << parsed.error();
  EXPECT_TRUE(parsed->families.at("ptzcal_calibration_age_seconds").samples.empty());
  EXPECT_TRUE(parsed->families.at("ptzcal_drift_px").samples.empty());
  EXPECT_TRUE(parsed->families.at("ptzcal_focal_px").samples.empty());
  // Known outcomes start at zero so that increase() is defined before the first job.
  EXPECT_EQ(parsed->Find("ptzcal_recalibrations_total", {{"outcome", "cancelled"}})->value, 0.0);
  EXPECT_EQ(parsed->Find("ptzcal_loop_latency_seconds_bucket", {{"le", "+Inf"}})->value, 0.0);
}

TEST(DaemonMetrics, LabelValuesAreEscaped) {
  DaemonMetrics m;
  m.CountDeviceError("odd \"kind\"\\with\nnewline");
  const auto text = RenderPrometheusText(m, 0.0);
  EXPECT_THAT(text, ::testing::HasSubstr(R"(kind="odd \"kind\"\\with\nnewline")"));
  auto parsed = ParsePrometheusText(text);
  ASSERT_TRUE(parsed) << parsed.error();
  EXPECT_EQ(parsed->Find("ptzcal_device_errors_total", {{"kind", "odd \"kind\"\\with\nnewline"}})->value, 1.0);
}

// The parser is what the other tests trust: it must refuse what the specification refuses.
TEST(PrometheusTextParser, RefusesMalformedExpositions) {
  const char* bad[] = {
      "x 1",                                               // no final line feed
      "# TYPE x gauge\n# TYPE x gauge\nx 1\n",             // second TYPE
      "x 1\n# TYPE x gauge\n",                             // TYPE after the samples
      "# TYPE x gauge\nx{a=\"1\"} 1\nx{a=\"1\"} 2\n",      // repeated series
      "# TYPE x gauge\nx{1a=\"1\"} 1\n",                   // bad label name
      "# TYPE x gauge\nx{a=\"\\q\"} 1\n",                  // bad escape
      "# TYPE x gauge\nx one\n",                           // bad value
      "# TYPE x gauge\n# TYPE y gauge\ny 1\nx 1\n",        // family split
      "# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_sum 1\nh_count 1\n",  // no +Inf bucket
      "# TYPE h histogram\nh_bucket{le=\"1\"} 2\nh_bucket{le=\"+Inf\"} 1\nh_sum 1\nh_count 1\n",
      "# TYPE h histogram\nh_bucket{le=\"+Inf\"} 2\nh_sum 1\nh_count 1\n",  // +Inf != count
      "# TYPE x wibble\nx 1\n",                             // unknown type
  };
  for (const char* text : bad) EXPECT_FALSE(ParsePrometheusText(text)) << text;
  EXPECT_TRUE(ParsePrometheusText("# HELP x a\n# TYPE x gauge\nx{a=\"\\\"\"} NaN 123\n"));
}

#ifdef PTZCAL_PROMTOOL
TEST(DaemonMetrics, PromtoolAcceptsTheExposition) {
  char path[] = "/tmp/ptzcal-metrics-XXXXXX";
  const int fd = mkstemp(path);
  ASSERT_GE(fd, 0);
  close(fd);
  std::ofstream(path) << RenderPrometheusText(BusyMetrics(), 1090.0);
  const std::string cmd = std::string(PTZCAL_PROMTOOL) + " check metrics < " + path + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (fgets(buf, sizeof buf, p)) out += buf;
  const int status = pclose(p);
  unlink(path);
  EXPECT_EQ(status, 0) << out;
  EXPECT_EQ(out, "") << "promtool lint findings";
}
#endif

}  // namespace
}  // namespace ptzcal::daemon
