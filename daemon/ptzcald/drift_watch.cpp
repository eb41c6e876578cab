// The online monitor's part of the loop: after a client's move, wait for the head to settle, grab
// the frame after, measure the drift against the committed calibration (drift_monitor.h) off the
// loop thread, publish it, and start a recalibration when configured to.
#include "daemon/core/log.h"
#include "daemon/ptzcald/commands.h"
#include "daemon/ptzcald/json_shapes.h"
#include "daemon/ptzcald/vision.h"
#include "daemon/ptzcald/zoom_query.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Server");

void OnDrift(ServerState& s, std::expected<DriftMeasurement, std::string> m) {
  if (!m) {
    PTZCAL_LOG(kLog, kDebug) << "monitor: no measurement: " << m.error();
    return;
  }
  s.last_drift = *m;
  const MonitorSection& cfg = s.options.config.monitor;
  const double thr = cfg.drift_threshold_px;
  const bool over = m->disagreement_px > thr;
  std::string action = "none";
  if (over) {
    action = "warn";
    PTZCAL_LOG(kLog, kWarning) << "monitor: the calibration disagrees with the images by " << m->disagreement_px
                               << " px (threshold " << thr << ")";
    const int64_t now = s.now_ms();
    if (cfg.action == "recalibrate" && !s.job &&
        (s.last_monitor_job_ms < 0 || now - s.last_monitor_job_ms >= 1000LL * cfg.min_interval_s)) {
      s.last_monitor_job_ms = now;
      action = "recalibrate";
      StartJob(s, s.options.config.recalibration.zoom_settings, 0, nullptr);
    }
  }
  s.out.Broadcast("drift", EncodeEvent("DRIFT", DriftEventJson(*m, thr, over, action)));
}

}  // namespace

void PollMonitor(ServerState& s) {
  if (!s.monitor_watch || s.monitor_watch->query_pending) return;
  if (s.job || s.now_ms() > s.monitor_watch->deadline_ms) {
    s.monitor_watch.reset();
    return;
  }
  s.monitor_watch->query_pending = true;
  const int grab_ms = s.options.config.frames.grab_timeout_ms;
  struct After {
    bool settled = false;
    bool still_moving = false;
    std::optional<drivers::Result<drivers::PtzPosition>> position;
    std::optional<drivers::Frame> frame;
  };
  s.OnDevice(
      [grab_ms](Devices& d) {
        After a;
        auto idle = d.ptz->WaitIdle(50);
        a.settled = idle.has_value();
        a.still_moving = !idle && idle.error().code == drivers::Errc::kTimeout;
        if (a.settled) {
          a.position = d.ptz->Position();
          if (*a.position && d.frames)
            if (auto f = d.frames->Grab(grab_ms)) a.frame = std::move(*f);
        }
        return a;
      },
      [&s](After a) {
        if (!s.monitor_watch) return;
        s.monitor_watch->query_pending = false;
        if (a.still_moving) return;  // not settled yet: poll again
        if (!a.settled || !a.position || !*a.position) {
          s.monitor_watch.reset();
          return;
        }
        const drivers::PtzPosition p = **a.position;
        ServerState::MonitorWatch w = std::move(*s.monitor_watch);
        s.monitor_watch.reset();
        if (!a.frame || !s.store.current()) return;
        auto cal = CalibrationAtRaw(*s.store.current(), p.zoom_raw, s.capabilities);
        if (!cal) return;
        DriftInput in{w.before.grey, a.frame->grey, w.position_before, p, cal->calibration, std::nullopt};
        if (s.store.current()->head) in.head = s.store.current()->head->geometry;
        s.compute.Post([&s, in] {
          // The module is loaded by the first check that needs it; a load failure is no drift.
          auto vision = Vision();
          auto m = vision ? (*vision)->MeasureDrift(in)
                          : std::expected<DriftMeasurement, std::string>(std::unexpected(vision.error()));
          s.out.Post([&s, m] { OnDrift(s, m); });
        });
      });
}

}  // namespace ptzcal::daemon
