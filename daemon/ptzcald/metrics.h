// ptzcald's metrics for fleet telemetry, and their rendering in the Prometheus text exposition
// format (version 0.0.4: https://prometheus.io/docs/instrumenting/exposition_formats/). The names,
// types and labels are a contract, listed in docs/telemetry.md; the `metrics` command
// (docs/protocol.md) and the [telemetry] textfile both serve RenderPrometheusText().
// The event loop owns one DaemonMetrics and updates it; nothing here is thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

namespace ptzcal::daemon {

// A cumulative histogram with fixed upper bounds (seconds), as Prometheus defines it.
class LatencyHistogram {
 public:
  // From 100 us (an idle wake-up) to 2.5 s (a loop stalled by a slow client or a bug).
  static constexpr std::array<double, 12> kUpperBounds = {0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005,
                                                          0.01,   0.025,   0.05,   0.1,   0.5,    2.5};
  void Observe(double seconds);
  uint64_t count() const { return count_; }
  double sum() const { return sum_; }
  // Observations <= kUpperBounds[i] (cumulative).
  uint64_t CumulativeCount(size_t i) const;

 private:
  std::array<uint64_t, kUpperBounds.size()> buckets_{};  // per bucket, not cumulative
  uint64_t count_ = 0;
  double sum_ = 0.0;
};

struct FocalSample {
  double focal_px = 0.0;
  std::optional<double> focal_stddev_px;  // absent when the bundle gave no uncertainty
};

struct DaemonMetrics {
  DaemonMetrics();

  // When the committed calibration was made (seconds since the epoch); none before the first.
  std::optional<double> calibration_time_unix_s;
  // The committed calibration's focal length per calibrated zoom setting (raw zoom position).
  std::map<int64_t, FocalSample> focal_by_zoom_raw;
  // The last drift monitor measurement (px); none before the first.
  std::optional<double> drift_px;
  // Counters. The label values known in advance start at 0, so that a rate() over them is defined
  // before the first event (Prometheus' advice for labelled counters).
  std::map<std::string, uint64_t> recalibrations;   // outcome: done | failed | cancelled
  std::map<std::string, uint64_t> device_errors;    // kind: the drivers' Errc, e.g. timeout
  std::map<std::string, uint64_t> protocol_errors;  // code: the protocol's error codes
  int clients = 0;
  LatencyHistogram loop_latency;

  void CountRecalibration(std::string_view outcome) { ++recalibrations[std::string(outcome)]; }
  void CountDeviceError(std::string_view kind) { ++device_errors[std::string(kind)]; }
  void CountProtocolError(std::string_view code) { ++protocol_errors[std::string(code)]; }
};

// The counters and the latency histogram, bumped from the loop, the job thread and the device
// thread alike; Snapshot() copies them for rendering. One per process (DaemonMetricsRegistry()),
// so that the code that meets an error counts it where it is, without a path back to the loop.
class MetricsRegistry {
 public:
  void CountRecalibration(std::string_view outcome);
  void CountDeviceError(std::string_view kind);
  void CountProtocolError(std::string_view code);
  void ObserveLoopLatency(double seconds);
  DaemonMetrics Snapshot() const;

 private:
  mutable std::mutex mutex_;
  DaemonMetrics metrics_;
};

MetricsRegistry& DaemonMetricsRegistry();

// The exposition text at time now_unix_s (for the calibration's age). Every metric has its HELP
// and TYPE lines even when it has no sample yet (no calibration, no drift measurement).
std::string RenderPrometheusText(const DaemonMetrics& metrics, double now_unix_s);

// A label value escaped as the format requires (backslash, double quote, newline).
std::string EscapeLabelValue(std::string_view value);

}  // namespace ptzcal::daemon
