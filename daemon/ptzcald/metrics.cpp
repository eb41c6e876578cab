#include "daemon/ptzcald/metrics.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

namespace ptzcal::daemon {
namespace {

// Go's strconv.ParseFloat reads what the format allows: decimal or exponent notation, NaN,
// +Inf and -Inf. The shortest round-trip representation in %g style (as Go's FormatFloat(v, 'g', -1)
// writes it, so le="0.0001" reads as in every other exporter) keeps focal lengths exact.
std::string FormatValue(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[64];
  auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general);
  if (ec != std::errc()) return "NaN";
  return std::string(buf, end);
}

std::string FormatValue(uint64_t v) { return std::to_string(v); }

void Family(std::string& out, std::string_view name, std::string_view type, std::string_view help) {
  out += "# HELP ";
  out += name;
  out += ' ';
  out += help;
  out += "\n# TYPE ";
  out += name;
  out += ' ';
  out += type;
  out += '\n';
}

template <typename V>
void Sample(std::string& out, std::string_view name, std::string_view labels, V value) {
  out += name;
  if (!labels.empty()) {
    out += '{';
    out += labels;
    out += '}';
  }
  out += ' ';
  out += FormatValue(value);
  out += '\n';
}

std::string Label(std::string_view key, std::string_view value) {
  return std::string(key) + "=\"" + EscapeLabelValue(value) + "\"";
}

}  // namespace

void LatencyHistogram::Observe(double seconds) {
  if (!(seconds >= 0.0)) seconds = 0.0;  // a clock step backwards, or NaN: count it as instant
  for (size_t i = 0; i < kUpperBounds.size(); ++i) {
    if (seconds <= kUpperBounds[i]) {
      ++buckets_[i];
      break;
    }
  }
  ++count_;
  sum_ += seconds;
}

uint64_t LatencyHistogram::CumulativeCount(size_t i) const {
  uint64_t n = 0;
  for (size_t k = 0; k <= i && k < buckets_.size(); ++k) n += buckets_[k];
  return n;
}

DaemonMetrics::DaemonMetrics() {
  for (const char* outcome : {"done", "failed", "cancelled"}) recalibrations[outcome] = 0;
}

void MetricsRegistry::CountRecalibration(std::string_view outcome) {
  std::lock_guard lock(mutex_);
  metrics_.CountRecalibration(outcome);
}

void MetricsRegistry::CountDeviceError(std::string_view kind) {
  std::lock_guard lock(mutex_);
  metrics_.CountDeviceError(kind);
}

void MetricsRegistry::CountProtocolError(std::string_view code) {
  std::lock_guard lock(mutex_);
  metrics_.CountProtocolError(code);
}

void MetricsRegistry::ObserveLoopLatency(double seconds) {
  std::lock_guard lock(mutex_);
  metrics_.loop_latency.Observe(seconds);
}

DaemonMetrics MetricsRegistry::Snapshot() const {
  std::lock_guard lock(mutex_);
  return metrics_;
}

MetricsRegistry& DaemonMetricsRegistry() {
  static MetricsRegistry* registry = new MetricsRegistry;  // never destroyed: threads may outlive main
  return *registry;
}

std::string EscapeLabelValue(std::string_view value) {
  std::string out;
  out.reserve(value.size());
  for (char c : value) {
    if (c == '\\') out += "\\\\";
    else if (c == '"') out += "\\\"";
    else if (c == '\n') out += "\\n";
    else out += c;
  }
  return out;
}

std::string RenderPrometheusText(const DaemonMetrics& m, double now_unix_s) {
  std::string out;
  out.reserve(4096);

  Family(out, "ptzcal_calibration_age_seconds", "gauge",
         "Seconds since the committed calibration was made (no sample before the first commit).");
  if (m.calibration_time_unix_s)
    Sample(out, "ptzcal_calibration_age_seconds", "", std::max(0.0, now_unix_s - *m.calibration_time_unix_s));

  Family(out, "ptzcal_focal_px", "gauge", "Focal length of the committed calibration per calibrated zoom setting, px.");
  for (const auto& [zoom_raw, s] : m.focal_by_zoom_raw)
    Sample(out, "ptzcal_focal_px", Label("zoom_raw", std::to_string(zoom_raw)), s.focal_px);

  Family(out, "ptzcal_focal_stddev_px", "gauge",
         "Standard deviation of the committed focal length per calibrated zoom setting, px.");
  for (const auto& [zoom_raw, s] : m.focal_by_zoom_raw)
    if (s.focal_stddev_px)
      Sample(out, "ptzcal_focal_stddev_px", Label("zoom_raw", std::to_string(zoom_raw)), *s.focal_stddev_px);

  Family(out, "ptzcal_drift_px", "gauge",
         "Disagreement of the last drift monitor measurement with the calibration, px.");
  if (m.drift_px) Sample(out, "ptzcal_drift_px", "", *m.drift_px);

  Family(out, "ptzcal_recalibrations_total", "counter", "Recalibration jobs ended, by outcome.");
  for (const auto& [outcome, n] : m.recalibrations)
    Sample(out, "ptzcal_recalibrations_total", Label("outcome", outcome), n);

  Family(out, "ptzcal_device_errors_total", "counter", "Errors of the PTZ head and the camera, by kind.");
  for (const auto& [kind, n] : m.device_errors) Sample(out, "ptzcal_device_errors_total", Label("kind", kind), n);

  Family(out, "ptzcal_protocol_errors_total", "counter", "Error replies sent to clients, by protocol error code.");
  for (const auto& [code, n] : m.protocol_errors)
    Sample(out, "ptzcal_protocol_errors_total", Label("code", code), n);

  Family(out, "ptzcal_clients", "gauge", "Clients connected to the daemon's socket.");
  Sample(out, "ptzcal_clients", "", static_cast<uint64_t>(std::max(0, m.clients)));

  Family(out, "ptzcal_loop_latency_seconds", "histogram",
         "Time the event loop spent handling one wake-up (what delays every other client), seconds.");
  const auto& h = m.loop_latency;
  for (size_t i = 0; i < LatencyHistogram::kUpperBounds.size(); ++i)
    Sample(out, "ptzcal_loop_latency_seconds_bucket", Label("le", FormatValue(LatencyHistogram::kUpperBounds[i])),
           h.CumulativeCount(i));
  Sample(out, "ptzcal_loop_latency_seconds_bucket", Label("le", "+Inf"), h.count());
  Sample(out, "ptzcal_loop_latency_seconds_sum", "", h.sum());
  Sample(out, "ptzcal_loop_latency_seconds_count", "", h.count());
  return out;
}

}  // namespace ptzcal::daemon
