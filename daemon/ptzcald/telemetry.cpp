#include "daemon/ptzcald/telemetry.h"

#include <cmath>
#include <ctime>
#include <memory>

#include "base/log.h"
#include "calib/io/atomic_file.h"
#include "daemon/ptzcald/metrics.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Telemetry");

constexpr drivers::Errc kDeviceKinds[] = {
    drivers::Errc::kTimeout,  drivers::Errc::kGarbledReply, drivers::Errc::kDeviceError, drivers::Errc::kBusy,
    drivers::Errc::kDeviceGone, drivers::Errc::kNotOpen,    drivers::Errc::kIo,          drivers::Errc::kNotSupported,
};

// "2026-12-17T12:00:00Z" (UtcTimestamp) as seconds since the epoch; NaN when it does not parse.
double UnixSeconds(const std::string& iso) {
  std::tm tm{};
  const char* end = strptime(iso.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (end == nullptr || *end != '\0') return std::nan("");
  return static_cast<double>(timegm(&tm));
}

}  // namespace

std::string_view DeviceErrorKind(drivers::Errc code) {
  switch (code) {
    case drivers::Errc::kTimeout: return "timeout";
    case drivers::Errc::kGarbledReply: return "garbled-reply";
    case drivers::Errc::kDeviceError: return "device-error";
    case drivers::Errc::kBusy: return "busy";
    case drivers::Errc::kDeviceGone: return "device-gone";
    case drivers::Errc::kNotOpen: return "not-open";
    case drivers::Errc::kIo: return "io";
    case drivers::Errc::kNotSupported: return "not-supported";
    case drivers::Errc::kInvalidArgument: return "invalid-argument";
    case drivers::Errc::kOutOfLimits: return "out-of-limits";
  }
  return "io";
}

void CountDeviceError(const drivers::Error& error) {
  if (error.code == drivers::Errc::kInvalidArgument || error.code == drivers::Errc::kOutOfLimits) return;
  DaemonMetricsRegistry().CountDeviceError(DeviceErrorKind(error.code));
}

std::string RenderMetrics(const ServerState& s) {
  DaemonMetrics m = DaemonMetricsRegistry().Snapshot();
  for (drivers::Errc k : kDeviceKinds) m.device_errors.try_emplace(std::string(DeviceErrorKind(k)), 0);
  for (int i = 0; i <= static_cast<int>(Errc::kInternal); ++i)
    m.protocol_errors.try_emplace(std::string(WireName(static_cast<Errc>(i))), 0);
  if (const auto& cur = s.store.current()) {
    const double t = UnixSeconds(cur->committed_at);
    if (std::isfinite(t)) m.calibration_time_unix_s = t;
    for (const ZoomCalibration& z : cur->zooms) {
      FocalSample f;
      f.focal_px = z.intrinsics.fx;
      // A zero standard deviation means the parameter was held fixed: no uncertainty to report.
      if (z.stddev.fx > 0.0) f.focal_stddev_px = z.stddev.fx;
      m.focal_by_zoom_raw[static_cast<int64_t>(std::llround(z.zoom_raw))] = f;
    }
  }
  if (s.last_drift) m.drift_px = s.last_drift->disagreement_px;
  m.clients = static_cast<int>(s.out.ClientCount());
  return RenderPrometheusText(m, static_cast<double>(std::time(nullptr)));
}

int64_t PollTelemetry(ServerState& s) {
  const auto& t = s.options.config.telemetry;
  if (t.textfile.empty()) return -1;
  const int64_t now = s.now_ms();
  const int64_t period_ms = static_cast<int64_t>(t.interval_s) * 1000;
  if (s.last_textfile_ms >= 0 && now - s.last_textfile_ms < period_ms) return period_ms - (now - s.last_textfile_ms);
  s.last_textfile_ms = now;
  // A write still in progress (a slow disk) is not queued behind: the next interval writes fresher
  // numbers.
  if (s.textfile_write_pending->exchange(true)) return period_ms;
  s.telemetry_writer.Post([path = t.textfile, text = RenderMetrics(s), pending = s.textfile_write_pending,
                           failing = s.textfile_failing] {
    // Said once when writes start failing and once when they work again, not every interval.
    if (auto w = calib::io::WriteFileAtomic(path, text); !w) {
      if (!failing->exchange(true)) PTZCAL_LOG(kLog, kWarning) << "metrics textfile: " << w.error().message;
    } else if (failing->exchange(false)) {
      PTZCAL_LOG(kLog, kNotice) << "metrics textfile: written again to " << path;
    }
    pending->store(false);
  });
  return period_ms;
}

}  // namespace ptzcal::daemon
