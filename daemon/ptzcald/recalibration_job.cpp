#include "daemon/ptzcald/recalibration_job.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <cstdio>
#include <thread>

#include "calib/core/rotation.h"
#include "daemon/core/log.h"
#include "daemon/ptzcald/errors.h"
#include "daemon/ptzcald/head_motion.h"
#include "daemon/ptzcald/vision.h"
#include "daemon/ptzcald/work_queue.h"

namespace ptzcal::daemon {
namespace {

PTZCAL_LOG_CATEGORY(kLog, "Recalibration");

constexpr int kDeviceCallTimeoutMs = 5000;  // a single driver interaction, bounded by the driver too
constexpr int kFirstGrabExtraMs = 30000;    // a frame source loading its module on the first grab
int64_t MonotonicNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// One thread (work_queue.h) that runs the job's image work in submission order while the job
// thread goes on driving the head, so that detection and solves overlap the next moves; a task's
// result comes back through a future. Work not begun when it is destroyed is dropped (its future
// reports a broken promise); the running one finishes.
class BackgroundWork {
 public:
  template <typename F>
  auto Submit(F fn) -> std::future<decltype(fn())> {
    auto task = std::make_shared<std::packaged_task<decltype(fn())()>>(std::move(fn));
    auto future = task->get_future();
    queue_.Post([task] { (*task)(); });
    return future;
  }

 private:
  WorkQueue queue_;
};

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

// An error with what the job was doing in front, its code kept.
Error Prefixed(const std::string& doing, Error e) {
  e.message = doing + e.message;
  return e;
}
Error Prefixed(const std::string& doing, const drivers::Error& e) { return Prefixed(doing, FromDriver(e)); }

const Error kCancelledError{Errc::kCancelled, "cancelled"};

std::string ZoomName(double zoom) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", zoom);
  return buf;
}

// Probe targets: image motion of at least kUsefulFraction of the frame (enough to measure the
// focal length to a fraction of a percent, and for the closed form to see the rotation), aiming at
// kAimFraction. The first probe is kFirstProbeDeg: small enough to keep the frames overlapping at
// any focal length a PTZ head has.
constexpr double kFirstProbeDeg = 0.1;
constexpr double kUsefulFraction = 0.1;
constexpr double kAimFraction = 0.2;
constexpr int kMaxProbes = 6;
// A probe grows the next one towards kAimFraction by at most kMaxProbeGrowth, or by at most
// kMaxProbeGrowthUnsure while the image moved less than kSureMotionPx (a motion that small is
// measured to a few per cent only, and a wrong jump could lose the overlap at a narrow field).
constexpr double kMaxProbeGrowth = 100.0;
constexpr double kMaxProbeGrowthUnsure = 10.0;
constexpr double kSureMotionPx = 1.0;
// The zoom chain halves a step whose frames do not match, down to this much normalised zoom.
constexpr double kMinZoomStep = 1.0 / 256.0;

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
  // Where the wall time goes: the head moving (command to idle, which is the pure motion time of
  // the plan), settling, grabbing, the bootstrap's measurements, the solves.
  using SteadyClock = std::chrono::steady_clock;
  const auto job_start = SteadyClock::now();
  double motion_s = 0, settle_s = 0, grab_s = 0, measure_s = 0, solve_s = 0;
  // Work on the background thread, overlapped with the motion: the ring frames' features
  // (features_background_s; features_wait_s the job then waited for the last of them) and the
  // solves (in solve_s; solve_wait_s is what the job waited for them after its overlapped moves,
  // plus the head estimate, which nothing overlaps).
  double features_background_s = 0, features_wait_s = 0, solve_wait_s = 0;
  auto since = [](SteadyClock::time_point t0) { return std::chrono::duration<double>(SteadyClock::now() - t0).count(); };
  auto record_timing = [&] {
    out.timing = {{"wall_s", since(job_start)}, {"motion_s", motion_s}, {"settle_s", settle_s},
                  {"grab_s", grab_s},           {"measure_s", measure_s}, {"solve_s", solve_s},
                  {"features_background_s", features_background_s}, {"features_wait_s", features_wait_s},
                  {"solve_wait_s", solve_wait_s}};
  };
  const Config& cfg = request.config;
  auto progress = [&](const std::string& stage, int step, int total, nlohmann::json extra = nlohmann::json::object()) {
    extra["job"] = request.id;
    extra["stage"] = stage;
    extra["step"] = step;
    extra["total"] = total;
    emit(std::move(extra));
  };
  // The return home after the last setting runs on a thread of its own while the job finishes its
  // solves (return_home below); whatever ends the job waits for it first.
  std::future<void> homing;
  auto fail = [&](Error why) {
    if (homing.valid()) homing.wait();
    record_timing();
    out.state = cancel ? JobOutcome::State::kCancelled : JobOutcome::State::kFailed;
    out.error = cancel ? kCancelledError : std::move(why);
    return out;
  };

  // The vision module is loaded at the first job; without it the job fails and says why.
  auto loaded_vision = Vision();
  if (!loaded_vision) return fail(Error{Errc::kInternal, loaded_vision.error()});
  VisionModule& vision = **loaded_vision;
  // Declared after everything its tasks use, so that it is joined first however the job ends.
  BackgroundWork background;

  // Where the head is now: it goes back there however the job ends.
  auto start = Await(worker.Call([](Devices& d) { return d.ptz->Position(); }), kDeviceCallTimeoutMs);
  if (!start) return fail(start.error());
  if (!*start) return fail(Prefixed("cannot read the head's position: ", start->error()));
  const drivers::PtzPosition home = **start;
  auto caps_or = Await(worker.Call([](Devices& d) { return d.ptz->Capabilities(); }), kDeviceCallTimeoutMs);
  if (!caps_or) return fail(caps_or.error());
  const drivers::PtzCapabilities caps = *caps_or;

  // The plan handed to the solver: the angle priors' sigma follows the head's step unless set.
  RecalibrationSection plan = cfg.recalibration;
  if (!(plan.prior_sigma_deg > 0)) {
    const double step = std::max(caps.pan_step_deg, caps.tilt_step_deg);
    plan.prior_sigma_deg = step > 0 ? step : 0.5;
  }
  const ApproachOptions approach = ApproachOptionsFrom(plan, cfg.limits);
  // When the last move was found settled (CLOCK_MONOTONIC, as frame timestamps): frames older
  // than that were taken while the head could still move.
  int64_t settled_at_ns = 0;

  auto position = [&]() -> Result<drivers::PtzPosition> {
    auto p = Await(worker.Call([](Devices& d) { return d.ptz->Position(); }), kDeviceCallTimeoutMs);
    if (!p) return std::unexpected(p.error());
    if (!*p) return std::unexpected(Prefixed("position: ", p->error()));
    return **p;
  };
  // Polls for idle in short device tasks so that other clients' requests interleave.
  auto wait_idle = [&](std::chrono::steady_clock::time_point deadline, bool honour_cancel) -> Result<void> {
    for (;;) {
      if (honour_cancel && cancel) return std::unexpected(kCancelledError);
      auto w = Await(worker.Call([](Devices& d) { return d.ptz->WaitIdle(100); }), kDeviceCallTimeoutMs);
      if (!w) return std::unexpected(w.error());
      if (*w) return {};
      if (w->error().code != drivers::Errc::kTimeout)
        return std::unexpected(Prefixed("while waiting for the head: ", w->error()));
      if (std::chrono::steady_clock::now() > deadline)
        return MakeError(Errc::kDevice, "head did not settle within " + std::to_string(plan.settle_timeout_ms) + " ms");
    }
  };
  auto command = [&](const drivers::AbsoluteMove& m) -> Result<void> {
    auto r = Await(worker.Call([m](Devices& d) { return d.ptz->MoveAbsolute(m); }), kDeviceCallTimeoutMs);
    if (!r) return std::unexpected(r.error());
    if (!*r) return std::unexpected(Prefixed("move refused: ", r->error()));
    return {};
  };
  // Every move ends with an approach from below (head_motion.h), then waits for idle and for the
  // reported position to hold still for settle_interval_ms.
  auto move_and_settle = [&](const drivers::AbsoluteMove& m,
                             bool honour_cancel = true) -> Result<drivers::PtzPosition> {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(plan.settle_timeout_ms);
    auto now = position();
    if (!now) return std::unexpected(now.error());
    const auto t_motion = SteadyClock::now();
    if (auto pre = PrePosition(*now, m, approach)) {
      if (auto r = command(*pre); !r) return std::unexpected(r.error());
      if (auto w = wait_idle(deadline, honour_cancel); !w) return std::unexpected(w.error());
    }
    if (auto r = command(m); !r) return std::unexpected(r.error());
    if (auto w = wait_idle(deadline, honour_cancel); !w) return std::unexpected(w.error());
    motion_s += since(t_motion);
    const auto t_settle = SteadyClock::now();
    struct AddOnExit {
      double* sum;
      std::function<double()> elapsed;
      ~AddOnExit() { *sum += elapsed(); }
    } add_settle{&settle_s, [&] { return since(t_settle); }};
    SettleTracker settle(plan.settle_interval_ms, caps.pan_step_deg, caps.tilt_step_deg);
    const auto poll = std::chrono::milliseconds(std::clamp(plan.settle_interval_ms / 5, 10, 50));
    for (;;) {
      if (honour_cancel && cancel) return std::unexpected(kCancelledError);
      auto p = position();
      if (!p) return std::unexpected(p.error());
      settle.Update(*p, static_cast<int64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                 std::chrono::steady_clock::now().time_since_epoch())
                                                 .count()));
      if (settle.Settled()) {
        settled_at_ns = MonotonicNowNs();
        return *p;
      }
      if (std::chrono::steady_clock::now() > deadline)
        return MakeError(Errc::kDevice, "the reported position did not hold still for " +
                                            std::to_string(plan.settle_interval_ms) + " ms within " +
                                            std::to_string(plan.settle_timeout_ms) + " ms");
      std::this_thread::sleep_for(poll);
    }
  };

  // However the job ends, the head goes back where it was and settles there (bounded), so that the
  // next command sees it home.
  auto return_home_now = [&] {
    drivers::AbsoluteMove m;
    m.pan_deg = home.pan_deg;
    m.tilt_deg = home.tilt_deg;
    if (caps.has_zoom) m.zoom_raw = home.zoom_raw;
    auto r = move_and_settle(m, /*honour_cancel=*/false);
    if (!r)
      PTZCAL_LOG(kLog, kWarning) << "job " << request.id << ": could not return the head to where it was: " << r.error().message;
  };
  // Only the job thread calls these; while the head returns, that thread only solves.
  auto start_return_home = [&] {
    homing = std::async(std::launch::async, [&, log_job = request.id] {
      ScopedLogContext log_context(log_job, "");
      return_home_now();
    });
  };
  auto return_home = [&] {
    if (homing.valid()) {
      homing.get();  // under way (or done): that return is the one
      return;
    }
    return_home_now();
  };
  auto abort = [&](Error why) {
    return_home();
    return fail(std::move(why));
  };

  // The job's first frame may be the frame source's first: the mock camera then loads its
  // renderer module (and OpenCV) and builds its scene first, seconds on a loaded machine. Only
  // that call gets the extra time; a later grab that hangs is still caught at the usual bound.
  bool first_grab = true;
  auto grab = [&]() -> Result<drivers::Frame> {
    const auto t0 = SteadyClock::now();
    struct AddOnExit {
      double* sum;
      SteadyClock::time_point t0;
      ~AddOnExit() { *sum += std::chrono::duration<double>(SteadyClock::now() - t0).count(); }
    } add{&grab_s, t0};
    const int timeout = cfg.frames.grab_timeout_ms;
    const int64_t not_before_ns = settled_at_ns;
    auto f = Await(worker.Call([timeout, not_before_ns](Devices& d) -> drivers::Result<drivers::Frame> {
                     if (!d.frames) return drivers::MakeError(drivers::Errc::kNotOpen, "no frame source");
                     return GrabFrameTakenAfter(*d.frames, not_before_ns, timeout);
                   }),
                   timeout * kMaxGrabsForAFreshFrame + kDeviceCallTimeoutMs + (first_grab ? kFirstGrabExtraMs : 0));
    first_grab = false;
    if (!f) return std::unexpected(f.error());
    if (!*f) return std::unexpected(Prefixed("grab: ", f->error()));
    return std::move(**f);
  };
  auto features_of = [&](const drivers::Image& grey) -> Result<FeaturesHandle> {
    const auto t0 = SteadyClock::now();
    auto f = vision.BootstrapFeatures(grey);
    measure_s += since(t0);
    if (!f) return std::unexpected(Prefixed("features: ", FromCalib(f.error())));
    return std::move(*f);
  };

  // A frame's features detected on the background thread (with the seconds it took), for a frame
  // whose features are not needed before the head's next move.
  using PendingFeatures = std::future<std::pair<Result<FeaturesHandle>, double>>;
  auto detect_in_background = [&](const drivers::Image& grey) -> PendingFeatures {
    return background.Submit([&vision, grey] {
      const auto t0 = SteadyClock::now();
      auto f = vision.BootstrapFeatures(grey);
      return std::pair<Result<FeaturesHandle>, double>(
          f ? Result<FeaturesHandle>(std::move(*f)) : std::unexpected(Prefixed("features: ", FromCalib(f.error()))),
          std::chrono::duration<double>(SteadyClock::now() - t0).count());
    });
  };
  auto await_features = [&](PendingFeatures& pending) -> Result<FeaturesHandle> {
    const auto t_wait = SteadyClock::now();
    auto [f, seconds] = pending.get();
    features_background_s += seconds;
    features_wait_s += since(t_wait);
    return f;
  };

  // A settled view: the head moved and settled, one frame grabbed there and its features.
  struct SettledView {
    drivers::PtzPosition pose;
    drivers::Frame frame;
    FeaturesHandle features;
  };
  auto view_at = [&](const drivers::AbsoluteMove& m) -> Result<SettledView> {
    auto at = move_and_settle(m);
    if (!at) return std::unexpected(at.error());
    auto f = grab();
    if (!f) return std::unexpected(f.error());
    auto feats = features_of(f->grey);
    if (!feats) return std::unexpected(feats.error());
    return SettledView{*at, std::move(*f), std::move(*feats)};
  };

  // Settings in increasing zoom: each is reached from the one before by the zoom chain.
  std::vector<double> zooms = request.zoom_settings;
  std::sort(zooms.begin(), zooms.end());
  zooms.erase(std::unique(zooms.begin(), zooms.end()), zooms.end());
  const int nz = static_cast<int>(zooms.size());
  const double zoom_span_raw = caps.zoom_raw.max - caps.zoom_raw.min;

  // What the next setting starts from: the last calibrated setting's reference frame, the pose
  // it was taken at, and its calibration.
  struct Chain {
    FeaturesHandle features;
    drivers::PtzPosition pose;
    calib::Intrinsics intrinsics;
    calib::Distortion distortion;
    Eigen::Vector2d principal_point_sd_px = Eigen::Vector2d::Zero();
    double zoom = 0.0;
  };
  std::optional<Chain> chain;
  // The next setting's first zoom step, moved to and grabbed while the last setting was solving.
  std::optional<Result<SettledView>> prefetched_step;
  std::optional<calib::HeadGeometry> job_head;
  std::vector<JobSetting> job_settings;  // for the joint estimate of the head

  for (int zi = 0; zi < nz; ++zi) {
    const double zoom = zooms[zi];
    const std::string where = "zoom " + ZoomName(zoom);
    const double zoom_raw = caps.zoom_raw.min + zoom * zoom_span_raw;
    const nlohmann::json tag{{"zoom", zoom}, {"zoom_index", zi}, {"zoom_count", nz}};
    auto tagged = [&](nlohmann::json extra) {
      for (auto& [k, v] : tag.items()) extra[k] = v;
      return extra;
    };
    ZoomSolveInput input;
    input.zoom = zoom;
    input.zoom_raw = zoom_raw;
    input.head = job_head;
    if (request.previous)
      for (const ZoomCalibration& z : request.previous->zooms)
        if (std::abs(z.zoom_raw - zoom_raw) < 0.5) input.previous = z;

    // 1. The reference frame at this zoom, the head still, and what the zoom chain measures.
    drivers::PtzPosition ref_pose;
    drivers::Frame ref_frame;
    FeaturesHandle ref_features;
    Eigen::Vector2d principal_point;
    std::optional<double> chain_focal;
    std::optional<calib::PrincipalPointLink> chain_link;
    // The first setting's reference features are detected while the head makes the first probe.
    PendingFeatures ref_pending;
    if (!chain) {
      drivers::AbsoluteMove zm;
      zm.pan_deg = home.pan_deg;
      zm.tilt_deg = home.tilt_deg;
      if (caps.has_zoom) zm.zoom = zoom;
      auto at = move_and_settle(zm);
      if (!at) return abort(Prefixed(where + ": ", at.error()));
      auto f = grab();
      if (!f) return abort(Prefixed(where + ": ", f.error()));
      ref_pose = *at;
      ref_frame = std::move(*f);
      ref_pending = detect_in_background(ref_frame.grey);
      principal_point = calib::ImageSize{ref_frame.grey.width, ref_frame.grey.height}.Centre();
    } else {
      // Zoom with the head still, from the last calibrated setting; a step whose frames do not
      // match is halved (an intermediate step inserted) until they do.
      double z_cur = chain->zoom;
      FeaturesHandle cur_features = chain->features;
      calib::Intrinsics cur_k = chain->intrinsics;
      calib::Distortion cur_d = chain->distortion;
      double target = zoom;
      int steps = 0;
      // The steps compose to one map x -> map_s x + map_t from the last calibrated setting, with
      // map_var the per-axis variance it adds to a principal point carried through it.
      double map_s = 1.0;
      Eigen::Vector2d map_t = Eigen::Vector2d::Zero(), map_var = Eigen::Vector2d::Zero();
      while (z_cur < zoom) {
        if (cancel) return abort(kCancelledError);
        drivers::AbsoluteMove zm;
        zm.zoom = target;
        // The prefetched view's target is this setting's zoom, the first step's.
        Result<SettledView> view = prefetched_step && steps == 0 ? std::move(*prefetched_step) : view_at(zm);
        prefetched_step.reset();
        if (!view) return abort(Prefixed(where + ": ", view.error()));
        const calib::ImageSize size{view->frame.grey.width, view->frame.grey.height};
        const auto t_measure = SteadyClock::now();
        const ZoomStepMeasurement m = vision.MeasureZoomStep(cur_features, view->features, size, cur_k, cur_d);
        measure_s += since(t_measure);
        progress("zoom-step", ++steps, 0,
                 tagged({{"from", z_cur}, {"to", target}, {"registered", m.registered}, {"focal_ratio", m.focal_ratio},
                         {"reason", m.reason}}));
        if (!m.registered) {
          if (target - z_cur <= kMinZoomStep)
            return abort({Errc::kDegenerateMotion, where + ": the zoom step from " + ZoomName(z_cur) + " to " +
                                                       ZoomName(target) +
                                                       " could not be registered even at the smallest step: " + m.reason});
          target = 0.5 * (z_cur + target);
          continue;
        }
        PTZCAL_LOG(kLog, kInfo) << "job " << request.id << ": zoom " << z_cur << " -> " << target << ": focal ratio "
                                << m.focal_ratio << ", principal point (" << m.principal_point.x() << ", "
                                << m.principal_point.y() << "), fit rms " << m.rms_px << " px";
        cur_k = calib::Intrinsics::SquarePixels(cur_k.fx * m.focal_ratio, m.principal_point.x(), m.principal_point.y());
        map_t = m.focal_ratio * map_t + m.translation_px;
        map_var = m.focal_ratio * m.focal_ratio * map_var + m.map_sd_px.cwiseAbs2();
        map_s *= m.focal_ratio;
        cur_features = std::move(view->features);
        z_cur = target;
        ref_pose = view->pose;
        ref_frame = std::move(view->frame);
        target = zoom;
      }
      ref_features = std::move(cur_features);
      principal_point = {cur_k.cx, cur_k.cy};
      chain_focal = cur_k.fx;
      // The carried principal point is this setting's prior when the last setting's is known.
      const Eigen::Vector2d sd =
          (map_s * map_s * chain->principal_point_sd_px.cwiseAbs2() + map_var).cwiseSqrt();
      if (chain->principal_point_sd_px.minCoeff() > 0.0 && sd.allFinite() && sd.minCoeff() > 0.0)
        input.principal_point_prior = ZoomSolveInput::PrincipalPointPrior{principal_point, sd};
      // For the job's joint solve, the chain as a link between the two settings' principal points
      // (through its zoom centre, which needs a zoom ratio away from 1).
      if (std::abs(map_s - 1.0) > 0.02 && map_var.minCoeff() > 0.0) {
        calib::PrincipalPointLink link;
        link.zoom_centre_px = map_t / (1.0 - map_s);
        link.sigma_px = map_var.cwiseSqrt();
        chain_link = link;
      }
      PTZCAL_LOG(kLog, kInfo) << "job " << request.id << ": " << where << ": the zoom chain carries the principal point to ("
                              << principal_point.x() << ", " << principal_point.y() << ") sd (" << sd.x() << ", "
                              << sd.y() << ")"
                              << (chain_link ? ", zoom centre (" + std::to_string(chain_link->zoom_centre_px.x()) +
                                                   ", " + std::to_string(chain_link->zoom_centre_px.y()) + ")"
                                             : std::string());
    }
    input.image_size = {ref_frame.grey.width, ref_frame.grey.height};
    auto need_ref_features = [&]() -> Result<void> {
      if (!ref_pending.valid()) return {};
      auto f = await_features(ref_pending);
      if (!f) return std::unexpected(f.error());
      ref_features = std::move(*f);
      return {};
    };

    // 2. Probe: pan, then tilt, from the reference pose, growing from kFirstProbeDeg until the
    // image moves by a useful fraction of the frame.
    struct AxisProbe {
      std::optional<double> focal_px, closed_form_px;
      double weight = 0.0;
    };
    auto probe_axis = [&](bool pan_axis, double first_deg) -> Result<AxisProbe> {
      const drivers::AxisRange lim = pan_axis ? approach.pan_limits_deg : approach.tilt_limits_deg;
      const double base = pan_axis ? ref_pose.pan_deg : ref_pose.tilt_deg;
      // Room on each side; the approach from below needs approach_deg under the lower pose.
      const double up_room = lim.max - base;
      const double down_room = base - lim.min;
      double delta = first_deg;
      AxisProbe best;
      std::string last_reason = "no probe fitted inside the limits";
      for (int k = 0; k < kMaxProbes; ++k) {
        if (cancel) return std::unexpected(kCancelledError);
        const double sign = up_room >= delta || up_room >= down_room ? 1.0 : -1.0;
        const double room = sign > 0 ? up_room : down_room;
        const double d = std::min(delta, room);
        if (!(d > 0)) break;
        drivers::AbsoluteMove m;
        m.pan_deg = ref_pose.pan_deg + (pan_axis ? sign * d : 0.0);
        m.tilt_deg = ref_pose.tilt_deg + (pan_axis ? 0.0 : sign * d);
        auto view = view_at(m);
        if (!view) return std::unexpected(view.error());
        if (auto r = need_ref_features(); !r) return std::unexpected(r.error());
        const auto t_measure = SteadyClock::now();
        const ProbeMeasurement pm = vision.MeasureProbe(ref_features, view->features, input.image_size, principal_point,
                                                 ref_pose.pan_deg, ref_pose.tilt_deg, view->pose.pan_deg, view->pose.tilt_deg);
        measure_s += since(t_measure);
        nlohmann::json ev = tagged({{"axis", pan_axis ? "pan" : "tilt"}, {"angle_deg", sign * d}, {"registered", pm.registered},
                                    {"motion_fraction", pm.motion_fraction}});
        if (pm.focal_px) ev["focal_px"] = *pm.focal_px;
        if (pm.closed_form_focal_px) ev["closed_form_focal_px"] = *pm.closed_form_focal_px;
        progress("probe", k + 1, kMaxProbes, ev);
        if (!pm.registered) {
          last_reason = "the " + std::string(pan_axis ? "pan" : "tilt") + " probe of " + std::to_string(d) +
                        " deg could not be registered with the reference: " + pm.reason;
          if (best.focal_px) break;  // a useful measurement exists; larger moves lose overlap
          if (k > 0) {
            delta *= 0.5;
            continue;
          }
          return MakeError(Errc::kDegenerateMotion, last_reason);
        }
        if (pm.focal_px) {
          best.focal_px = pm.focal_px;
          best.closed_form_px = pm.closed_form_focal_px;
          best.weight = pm.motion_fraction;
        }
        if (pm.motion_fraction >= kUsefulFraction || d < delta) break;  // useful, or the limits allow no more
        const double max_grow = pm.motion_px.norm() >= kSureMotionPx ? kMaxProbeGrowth : kMaxProbeGrowthUnsure;
        const double grow = pm.motion_fraction > 0 ? kAimFraction / pm.motion_fraction : max_grow;
        delta = d * std::clamp(grow, 1.5, max_grow);
      }
      if (!best.focal_px) return MakeError(Errc::kDegenerateMotion, last_reason);
      return best;
    };
    auto pan_probe = probe_axis(true, kFirstProbeDeg);
    if (!pan_probe && pan_probe.error().code == Errc::kCancelled) return abort(kCancelledError);
    // The tilt probe starts from what the pan probe measured.
    double tilt_first = kFirstProbeDeg;
    if (pan_probe && pan_probe->focal_px)
      tilt_first = std::max(kFirstProbeDeg, calib::RadToDeg(std::atan(kAimFraction * input.image_size.height / *pan_probe->focal_px)));
    auto tilt_probe = probe_axis(false, tilt_first);
    if (!tilt_probe && tilt_probe.error().code == Errc::kCancelled) return abort(kCancelledError);
    if (!pan_probe && !tilt_probe)
      return abort({pan_probe.error().code, where + ": the focal length could not be measured: " + pan_probe.error().message +
                                                "; " + tilt_probe.error().message});
    double wsum = 0, fsum = 0;
    for (const auto* p : {&pan_probe, &tilt_probe})
      if (*p && (*p)->focal_px) {
        const double w = std::max((*p)->weight, 1e-3);
        wsum += w;
        fsum += w * *(*p)->focal_px;
      }
    const double focal = fsum / wsum;
    PTZCAL_LOG(kLog, kInfo) << "job " << request.id << ": " << where << ": probed focal " << focal << " px"
                            << (chain_focal ? ", zoom chain " + std::to_string(*chain_focal) + " px" : std::string());
    progress("bootstrap", zi + 1, nz, tagged({{"focal_px", focal}, {"principal_point", {principal_point.x(), principal_point.y()}}}));
    if (chain_focal && std::abs(focal / *chain_focal - 1.0) > 0.25)
      return abort({Errc::kRejected, where + ": the probed focal length (" + std::to_string(focal) +
                                         " px) and the zoom chain's (" + std::to_string(*chain_focal) +
                                         " px) disagree by more than 25%"});

    // 3. The ring, planned from the focal just measured.
    if (auto r = need_ref_features(); !r) return abort(Prefixed(where + ": ", r.error()));
    // Each frame's features are detected on the background thread while the head moves on to
    // the next pose; the solve takes them as they are.
    const auto poses = PlanPoses(home.pan_deg, home.tilt_deg, focal, input.image_size, plan, cfg.limits);
    const int total = static_cast<int>(poses.size());
    std::vector<PendingFeatures> ring_features;
    // The ring starts where the reference frame was taken (unless the limits shifted it): that
    // frame, grabbed there settled, is the ring's first, and the head goes straight on.
    const double same_pose_deg = 0.5 * std::max({caps.pan_step_deg, caps.tilt_step_deg, 1e-6});
    const bool reuse_reference = std::abs(poses[0].pan_deg - ref_pose.pan_deg) <= same_pose_deg &&
                                 std::abs(poses[0].tilt_deg - ref_pose.tilt_deg) <= same_pose_deg;
    for (int i = 0; i < total; ++i) {
      if (cancel) return abort(kCancelledError);
      progress("capture", i + 1, total, tag);
      if (i == 0 && reuse_reference) {
        input.frames.push_back({ref_frame.grey, ref_pose.pan_deg, ref_pose.tilt_deg, ref_pose.zoom, ref_pose.zoom_raw,
                                ref_features});
        ring_features.emplace_back();  // its features are the reference's, already there
        continue;
      }
      drivers::AbsoluteMove m;
      m.pan_deg = poses[i].pan_deg;
      m.tilt_deg = poses[i].tilt_deg;
      auto at = move_and_settle(m);
      if (!at) return abort(Prefixed(where + ": ", at.error()));
      auto frame = grab();
      if (!frame) return abort(Prefixed(where + ": ", frame.error()));
      input.frames.push_back({frame->grey, at->pan_deg, at->tilt_deg, at->zoom, at->zoom_raw, nullptr});
      ring_features.push_back(detect_in_background(frame->grey));
    }
    for (int i = 0; i < total; ++i) {
      if (!ring_features[i].valid()) continue;
      auto f = await_features(ring_features[i]);
      if (!f) return abort(Prefixed(where + ": frame " + std::to_string(i) + ": ", f.error()));
      input.frames[i].features = std::move(*f);
    }
    input.tracks_out = std::make_shared<std::vector<calib::BundleObservation>>();
    // The solve runs on the background thread while the head makes the moves that do not depend
    // on its result: back to the ring's first pose and the next setting's first zoom step (moved
    // to, grabbed, its features), or, after the last setting, the return home.
    auto solving = background.Submit([&, log_job = request.id] {
      ScopedLogContext log_context(log_job, "");
      const auto t0 = SteadyClock::now();
      auto r = solve(input, plan, cancel, [&](const std::string& stage, int step, int total_steps) {
        progress(stage, step, total_steps, tag);
      });
      return std::pair<Result<ZoomCalibration>, double>(std::move(r), since(t0));
    });
    Result<drivers::PtzPosition> chain_pose = MakeError(Errc::kInternal, "no chain pose");
    if (zi + 1 < nz) {
      // Back to the ring's first pose (approached from below, so that the head points where it did
      // when that frame was grabbed), from where the next setting zooms.
      drivers::AbsoluteMove back;
      back.pan_deg = poses.front().pan_deg;
      back.tilt_deg = poses.front().tilt_deg;
      chain_pose = move_and_settle(back);
      if (chain_pose && caps.has_zoom) {
        drivers::AbsoluteMove zm;
        zm.zoom = zooms[zi + 1];
        prefetched_step = view_at(zm);
      }
    } else {
      start_return_home();
    }
    const auto t_join = SteadyClock::now();
    auto [solved, solve_seconds] = solving.get();
    solve_wait_s += since(t_join);
    solve_s += solve_seconds;
    if (zi + 1 == nz) progress("return", 1, 1);  // after the solve's own progress, as documented
    if (!solved) return abort(Prefixed(where + ": ", solved.error()));
    if (zi + 1 < nz && !chain_pose) return abort(Prefixed(where + ": ", chain_pose.error()));
    // Validation before anything is committed.
    ZoomCalibration z = *solved;
    z.zoom = zoom;
    z.zoom_raw = zoom_raw;
    if (!(z.rms_px <= plan.max_rms_px))
      return abort({Errc::kRejected, where + ": residual " + std::to_string(z.rms_px) + " px exceeds max_rms_px " +
                                         std::to_string(plan.max_rms_px)});
    if (!(z.stddev.fx < 0.05 * z.intrinsics.fx))
      return abort({Errc::kPoorlyDetermined,
                    where + ": focal length poorly determined (stddev " + std::to_string(z.stddev.fx) + " px)"});
    if (input.previous) {
      const double change = std::abs(z.intrinsics.fx / input.previous->intrinsics.fx - 1.0);
      if (change > plan.max_focal_change)
        return abort({Errc::kRejected, where + ": focal changed by " + std::to_string(100 * change) +
                                           "% from the previous calibration (max_focal_change " +
                                           std::to_string(100 * plan.max_focal_change) + "%)"});
    }
    out.zooms.push_back(z);
    out.image_size = input.image_size;
    {
      JobSetting js;
      js.calibration = z;
      for (const CalibrationFrame& f : input.frames) js.reported.emplace_back(f.pan_deg, f.tilt_deg);
      js.tracks = std::move(*input.tracks_out);
      js.link_from_previous = chain_link;
      job_settings.push_back(std::move(js));
    }
    if (!job_head) {
      // The widest setting of the job pins the encoder; narrower ones use it.
      job_head = calib::HeadGeometry{};
      job_head->pan_scale = z.pan_scale;
      job_head->tilt_scale = z.tilt_scale;
    }

    // 4. The next setting zooms from the ring's first pose, where the head went during the solve.
    if (zi + 1 < nz) {
      FeaturesHandle feats = input.frames.front().features;
      chain = Chain{std::move(feats), *chain_pose, z.intrinsics, z.distortion, Eigen::Vector2d(z.stddev.cx, z.stddev.cy), zoom};
    }
  }
  if (cancel) return fail(kCancelledError);

  // The head's own geometry, jointly over every setting of the job (docs/head.md); the settings'
  // lenses are then the ones solved with the head in the model. A head that cannot be estimated
  // leaves the record without one, and the JOB event says why.
  {
    progress("head", 1, 1);
    const double quantisation = 1.0 / std::sqrt(12.0);  // a reading rounded to its step
    const double pan_sigma = cfg.recalibration.prior_sigma_deg > 0 ? cfg.recalibration.prior_sigma_deg
                             : caps.pan_step_deg > 0              ? caps.pan_step_deg * quantisation
                                                                  : 0.5;
    const double tilt_sigma = cfg.recalibration.prior_sigma_deg > 0 ? cfg.recalibration.prior_sigma_deg
                              : caps.tilt_step_deg > 0             ? caps.tilt_step_deg * quantisation
                                                                   : 0.5;
    const auto t_head = SteadyClock::now();
    auto head = vision.EstimateJobHead(job_settings, out.image_size, plan, pan_sigma, tilt_sigma);
    solve_s += since(t_head);
    solve_wait_s += since(t_head);
    if (cancel) return fail(kCancelledError);
    if (head) {
      out.head = head->head;
      for (size_t i = 0; i < out.zooms.size() && i < head->zooms.size(); ++i) out.zooms[i] = head->zooms[i];
      PTZCAL_LOG(kLog, kInfo) << "job " << request.id << ": head pan_scale " << head->head.geometry.pan_scale
                              << " tilt_scale " << head->head.geometry.tilt_scale << " tilt_offset "
                              << head->head.geometry.tilt_offset_deg << " collimation " << head->head.geometry.collimation_deg
                              << " trunnion " << head->head.geometry.trunnion_deg << " roll "
                              << head->head.geometry.camera_roll_deg << " (noise " << head->pixel_noise_px << " px, "
                              << since(t_head) << " s)";
    } else {
      out.head_error = head.error();
      PTZCAL_LOG(kLog, kWarning) << "job " << request.id << ": no head estimate: " << head.error();
    }
  }
  return_home();  // waits for the return started after the last setting
  record_timing();
  out.state = JobOutcome::State::kDone;
  return out;
}

}  // namespace ptzcal::daemon
