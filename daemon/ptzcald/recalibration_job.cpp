#include "daemon/ptzcald/recalibration_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "calib/core/rotation.h"
#include "calib/zoom/zoom_model.h"
#include "daemon/core/log.h"
#include "daemon/ptzcald/errors.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Recalibration");

constexpr int kDeviceCallTimeoutMs = 5000;  // a single driver interaction, bounded by the driver too

template <typename T>
Result<T> Await(std::future<T> f, int timeout_ms) {
  if (f.wait_for(std::chrono::milliseconds(timeout_ms)) != std::future_status::ready)
    return MakeError(Errc::kDevice, "device did not answer within " + std::to_string(timeout_ms) + " ms");
  try {
    return f.get();
  } catch (const std::future_error&) {
    return MakeError(Errc::kDevice, "device thread stopped");
  }
}

// A driver's error with what the job was doing, its code kept.
Error FromDriver(std::string_view doing, const drivers::Error& e) {
  Error out = daemon::FromDriver(e);
  out.message = std::string(doing) + ": " + out.message;
  return out;
}

std::string ZoomLabel(double zoom) { return "zoom " + std::to_string(zoom) + ": "; }

// An initial focal length for planning: the zoom model of the previous calibration, or a guess
// of 60 degrees horizontal field of view at zoom 0 growing 3x to zoom 1 (a typical small PTZ);
// the overlap target leaves room for a guess off by a factor of two either way.
double PlanningFocal(const std::optional<CalibrationRecord>& previous, double zoom_raw, double zoom,
                     calib::ImageSize size) {
  if (previous && !previous->zooms.empty()) {
    std::vector<calib::ZoomSetting> s;
    for (const ZoomCalibration& z : previous->zooms)
      s.push_back({z.zoom_raw, z.intrinsics, z.distortion, z.stddev});
    if (auto m = calib::ZoomModel::Fit(s)) {
      auto q = m->At(zoom_raw);
      if (!q.extrapolated) return q.intrinsics.fx;
      // Extrapolating: scale by the guess's zoom law from the nearest setting.
      const auto& near = std::abs(zoom_raw - m->settings().front().zoom_raw) <
                                 std::abs(zoom_raw - m->settings().back().zoom_raw)
                             ? previous->zooms.front()
                             : previous->zooms.back();
      return near.intrinsics.fx * std::pow(3.0, zoom - near.zoom);
    }
  }
  const double f_wide = 0.5 * size.width / std::tan(calib::DegToRad(30.0));
  return f_wide * std::pow(3.0, zoom);
}

}  // namespace

std::string_view ToString(JobOutcome::State s) {
  switch (s) {
    case JobOutcome::State::kDone: return "done";
    case JobOutcome::State::kFailed: return "failed";
    case JobOutcome::State::kCancelled: return "cancelled";
  }
  return "failed";
}

std::vector<PlannedPose> PlanPoses(double pan_deg, double tilt_deg, double focal_px, calib::ImageSize size,
                                   const RecalibrationSection& plan, const LimitsSection& limits) {
  const double hfov = 2.0 * calib::RadToDeg(std::atan(0.5 * size.width / focal_px));
  const double vfov = 2.0 * calib::RadToDeg(std::atan(0.5 * size.height / focal_px));
  const double dp = (1.0 - plan.overlap) * hfov;
  const double dt = (1.0 - plan.overlap) * vfov;
  // Ring order: pans first (they calibrate best, Hartley Section 12), then tilts, then diagonals.
  const std::pair<double, double> ring[] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, -1}, {1, -1}, {-1, 1},
                                            {2, 0}, {-2, 0}, {0, 2}, {0, -2}, {2, 1}, {-2, -1}, {2, -1}, {-2, 1}};
  std::vector<std::pair<double, double>> offsets{{0, 0}};
  for (const auto& r : ring) {
    if (static_cast<int>(offsets.size()) >= plan.poses_per_zoom) break;
    offsets.push_back(r);
  }
  double min_p = 0, max_p = 0, min_t = 0, max_t = 0;
  for (const auto& [a, b] : offsets) {
    min_p = std::min(min_p, a * dp);
    max_p = std::max(max_p, a * dp);
    min_t = std::min(min_t, b * dt);
    max_t = std::max(max_t, b * dt);
  }
  // Shift the whole pattern (reference included) so that it fits inside the limits.
  double cp = std::clamp(pan_deg, limits.pan_min_deg - min_p, limits.pan_max_deg - max_p);
  double ct = std::clamp(tilt_deg, limits.tilt_min_deg - min_t, limits.tilt_max_deg - max_t);
  if (limits.pan_max_deg - limits.pan_min_deg < max_p - min_p) cp = 0.5 * (limits.pan_min_deg + limits.pan_max_deg);
  if (limits.tilt_max_deg - limits.tilt_min_deg < max_t - min_t) ct = 0.5 * (limits.tilt_min_deg + limits.tilt_max_deg);
  std::vector<PlannedPose> poses;
  for (const auto& [a, b] : offsets) {
    PlannedPose p{cp + a * dp, ct + b * dt};
    // A range narrower than the pattern: the poses that do not fit are clamped, never commanded outside.
    p.pan_deg = std::clamp(p.pan_deg, limits.pan_min_deg, limits.pan_max_deg);
    p.tilt_deg = std::clamp(p.tilt_deg, limits.tilt_min_deg, limits.tilt_max_deg);
    poses.push_back(p);
  }
  return poses;
}

JobOutcome RunRecalibration(const JobRequest& request, DeviceWorker& worker, const SolveFn& solve,
                            const std::atomic<bool>& cancel, const EmitFn& emit) {
  JobOutcome out;
  const Config& cfg = request.config;
  auto progress = [&](const std::string& stage, int step, int total, nlohmann::json extra = nlohmann::json::object()) {
    extra["job"] = request.id;
    extra["stage"] = stage;
    extra["step"] = step;
    extra["total"] = total;
    emit(std::move(extra));
  };
  auto fail = [&](Error why) {
    out.state = cancel ? JobOutcome::State::kCancelled : JobOutcome::State::kFailed;
    out.error = cancel ? Error{Errc::kCancelled, "cancelled"} : std::move(why);
    return out;
  };

  // Where the head is now: it goes back there however the job ends.
  auto start = Await(worker.Call([](Devices& d) { return d.ptz->Position(); }), kDeviceCallTimeoutMs);
  if (!start) return fail(start.error());
  if (!*start) return fail(FromDriver("cannot read the head's position", start->error()));
  const drivers::PtzPosition home = **start;
  auto caps_or = Await(worker.Call([](Devices& d) { return d.ptz->Capabilities(); }), kDeviceCallTimeoutMs);
  if (!caps_or) return fail(caps_or.error());
  const drivers::PtzCapabilities caps = *caps_or;

  // Moves, then polls for idle in short device tasks so that other clients' requests interleave.
  auto move_and_settle = [&](const drivers::AbsoluteMove& m,
                             bool honour_cancel = true) -> Result<drivers::PtzPosition> {
    auto r = Await(worker.Call([m](Devices& d) { return d.ptz->MoveAbsolute(m); }), kDeviceCallTimeoutMs);
    if (!r) return std::unexpected(r.error());
    if (!*r) return std::unexpected(FromDriver("move refused", r->error()));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(cfg.recalibration.settle_timeout_ms);
    for (;;) {
      if (honour_cancel && cancel) return MakeError(Errc::kCancelled, "cancelled");
      auto w = Await(worker.Call([](Devices& d) { return d.ptz->WaitIdle(100); }), kDeviceCallTimeoutMs);
      if (!w) return std::unexpected(w.error());
      if (*w) break;
      if (w->error().code != drivers::Errc::kTimeout)
        return std::unexpected(FromDriver("while waiting for the head", w->error()));
      if (std::chrono::steady_clock::now() > deadline)
        return MakeError(Errc::kDevice,
                         "head did not settle within " + std::to_string(cfg.recalibration.settle_timeout_ms) + " ms");
    }
    auto p = Await(worker.Call([](Devices& d) { return d.ptz->Position(); }), kDeviceCallTimeoutMs);
    if (!p) return std::unexpected(p.error());
    if (!*p) return std::unexpected(FromDriver("position", p->error()));
    return **p;
  };

  // However the job ends, the head goes back where it was and settles there (bounded), so that the
  // next command sees it home.
  auto return_home = [&] {
    drivers::AbsoluteMove m;
    m.pan_deg = home.pan_deg;
    m.tilt_deg = home.tilt_deg;
    if (caps.has_zoom) m.zoom_raw = home.zoom_raw;
    auto r = move_and_settle(m, /*honour_cancel=*/false);
    if (!r)
      PTZCAL_LOG(kLog, kWarning) << "job " << request.id << ": could not return the head to where it was: " << r.error().message;
  };

  auto grab = [&]() -> Result<drivers::Frame> {
    const int timeout = cfg.frames.grab_timeout_ms;
    auto f = Await(worker.Call([timeout](Devices& d) -> drivers::Result<drivers::Frame> {
                     if (!d.frames) return drivers::MakeError(drivers::Errc::kNotOpen, "no frame source");
                     // The first frame after a move may have been exposed while moving: drop one.
                     if (auto first = d.frames->Grab(timeout); !first) return first;
                     return d.frames->Grab(timeout);
                   }),
                   timeout * 2 + kDeviceCallTimeoutMs);
    if (!f) return std::unexpected(f.error());
    if (!*f) return std::unexpected(FromDriver("grab", f->error()));
    return std::move(**f);
  };

  const int nz = static_cast<int>(request.zoom_settings.size());
  for (int zi = 0; zi < nz; ++zi) {
    const double zoom = request.zoom_settings[zi];
    const double zoom_raw = caps.zoom_raw.min + zoom * (caps.zoom_raw.max - caps.zoom_raw.min);
    ZoomSolveInput input;
    input.zoom = zoom;
    input.zoom_raw = zoom_raw;
    if (request.previous)
      for (const ZoomCalibration& z : request.previous->zooms)
        if (std::abs(z.zoom_raw - zoom_raw) < 0.5) input.previous = z;

    // Settle at the zoom first, so the focal estimate for planning matches what is grabbed.
    drivers::AbsoluteMove zm;
    zm.pan_deg = home.pan_deg;
    zm.tilt_deg = home.tilt_deg;
    if (caps.has_zoom) zm.zoom = zoom;
    auto settled = move_and_settle(zm);
    if (!settled) {
      return_home();
      return fail(settled.error());
    }
    auto first = grab();
    if (!first) {
      return_home();
      return fail(first.error());
    }
    input.image_size = {first->grey.cols, first->grey.rows};
    const double focal = PlanningFocal(request.previous, zoom_raw, zoom, input.image_size);
    const auto poses = PlanPoses(home.pan_deg, home.tilt_deg, focal, input.image_size, cfg.recalibration, cfg.limits);
    const int total = static_cast<int>(poses.size());
    for (int i = 0; i < total; ++i) {
      if (cancel) {
        return_home();
        return fail({Errc::kCancelled, "cancelled"});
      }
      progress("capture", i + 1, total, {{"zoom", zoom}, {"zoom_index", zi}, {"zoom_count", nz}});
      drivers::AbsoluteMove m;
      m.pan_deg = poses[i].pan_deg;
      m.tilt_deg = poses[i].tilt_deg;
      auto at = move_and_settle(m);
      if (!at) {
        return_home();
        return fail(at.error());
      }
      auto frame = grab();
      if (!frame) {
        return_home();
        return fail(frame.error());
      }
      input.frames.push_back({frame->grey, at->pan_deg, at->tilt_deg, at->zoom, at->zoom_raw});
    }
    auto solved = solve(input, cfg.recalibration, cancel, [&](const std::string& stage, int step, int total_steps) {
      progress(stage, step, total_steps, {{"zoom", zoom}, {"zoom_index", zi}, {"zoom_count", nz}});
    });
    if (!solved) {
      return_home();
      return fail({solved.error().code, ZoomLabel(zoom) + solved.error().message});
    }
    // Validation before anything is committed.
    ZoomCalibration z = *solved;
    z.zoom = zoom;
    z.zoom_raw = zoom_raw;
    if (!(z.rms_px <= cfg.recalibration.max_rms_px)) {
      return_home();
      return fail({Errc::kRejected, ZoomLabel(zoom) + "residual " + std::to_string(z.rms_px) +
                                        " px exceeds max_rms_px " + std::to_string(cfg.recalibration.max_rms_px)});
    }
    if (!(z.stddev.fx < 0.05 * z.intrinsics.fx)) {
      return_home();
      return fail({Errc::kPoorlyDetermined,
                   ZoomLabel(zoom) + "focal length poorly determined (stddev " + std::to_string(z.stddev.fx) + " px)"});
    }
    if (input.previous) {
      const double change = std::abs(z.intrinsics.fx / input.previous->intrinsics.fx - 1.0);
      if (change > cfg.recalibration.max_focal_change) {
        return_home();
        return fail({Errc::kRejected, ZoomLabel(zoom) + "focal changed by " + std::to_string(100 * change) +
                                          "% from the previous calibration (max_focal_change " +
                                          std::to_string(100 * cfg.recalibration.max_focal_change) + "%)"});
      }
    }
    out.zooms.push_back(z);
    out.image_size = input.image_size;
  }
  progress("return", 1, 1);
  return_home();
  if (cancel) return fail({Errc::kCancelled, "cancelled"});
  out.state = JobOutcome::State::kDone;
  return out;
}

}  // namespace ptzcal::daemon
