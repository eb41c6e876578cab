// A recalibration job: for each zoom setting, in increasing zoom, bootstrap the focal length by
// measurement (zoom_bootstrap.h: the zoom chain from the last calibrated setting with the head
// still, then pan and tilt probes growing from 0.1 deg), plan a ring of poses from it, move (every
// move approached from below and settled, head_motion.h), grab frames, run the front end and the
// solvers, validate the result against its residual, its standard deviations and the previous
// calibration, and hand it to the event loop to commit; the head always returns to where it was.
// Nothing in the plan assumes a zoom law or a field of view. It runs on its own thread (the long
// computation must not stall the event loop) and reaches the hardware only through the device
// thread.
#pragma once

#include <nlohmann/json.hpp>

#include <atomic>
#include <expected>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calib/bundle/rotating_bundle.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/config.h"
#include "daemon/core/error.h"
#include "daemon/ptzcald/device_worker.h"
#include "daemon/ptzcald/vision.h"
#include "drivers/common/image.h"

namespace ptzcal::daemon {

struct CalibrationFrame {
  drivers::Image grey;
  double pan_deg = 0.0;   // as the head reports them
  double tilt_deg = 0.0;
  double zoom = 0.0;
  double zoom_raw = 0.0;
  // Its features, when the job detected them already (while the head moved on); null: the solve
  // detects them. Either way the same (vision.h BootstrapFeatures uses the solve's options).
  FeaturesHandle features;
};

struct ZoomSolveInput {
  double zoom = 0.0;
  double zoom_raw = 0.0;
  calib::ImageSize image_size;
  std::vector<CalibrationFrame> frames;  // frames[0] is the reference
  std::optional<ZoomCalibration> previous;
  // The principal point as the zoom chain carried it here from the last calibrated setting (its
  // per-axis sd from that setting's and the zoom steps'), the solve's prior instead of the image
  // centre; nullopt at the first setting.
  struct PrincipalPointPrior {
    Eigen::Vector2d centre_px = Eigen::Vector2d::Zero();
    Eigen::Vector2d sd_px = Eigen::Vector2d::Zero();
  };
  std::optional<PrincipalPointPrior> principal_point_prior;
  // The head as a wider setting of the same job measured it. At narrow fields the encoder scale
  // and the focal length are confounded (image shift = focal x angle); with the head known, the
  // reported angles are corrected through it and its terms held, so the shift pins the focal.
  std::optional<calib::HeadGeometry> head;
  // When set, the solver leaves here the matched points it used (frame: index into `frames`;
  // point: a track id local to this setting; the distorted pixel), for the job's joint estimate of
  // the head over all its settings.
  std::shared_ptr<std::vector<calib::BundleObservation>> tracks_out;
};

// Progress inside a solve (stage name, step, total): SolveProgress, vision.h.

// The vision front end and the solvers, from frames to one zoom setting's calibration. Must return
// promptly (with an error) once `cancel` becomes true. The error's code says why (not-converged,
// poorly-determined, degenerate-motion, ...; daemon/core/error.h).
using SolveFn = std::function<Result<ZoomCalibration>(
    const ZoomSolveInput& input, const RecalibrationSection& plan, const std::atomic<bool>& cancel,
    const SolveProgress& progress)>;

// The SolveFn ptzcald uses: frame_solver.h's, through the vision module (vision.h), loaded at the
// first solve; a module that cannot be loaded fails the solve with an "internal" error saying why.
SolveFn MakeModuleSolver();

struct PlannedPose {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
};

// Poses for one zoom setting: the current pose first, then a ring around it whose offsets give
// the configured overlap for a camera of focal `focal_px` (as measured by the bootstrap) (a 3x3 grid for 9 poses; panning first,
// as Hartley advises), shifted as a whole to stay inside the soft limits.
std::vector<PlannedPose> PlanPoses(double pan_deg, double tilt_deg, double focal_px, calib::ImageSize size,
                                   const RecalibrationSection& plan, const LimitsSection& limits);

struct JobRequest {
  int64_t id = 0;
  std::vector<double> zoom_settings;  // normalised
  Config config;
  std::optional<CalibrationRecord> previous;
};

struct JobOutcome {
  enum class State { kDone, kFailed, kCancelled } state = State::kFailed;
  Error error;  // on kFailed and kCancelled: the code for the JOB event, and the reason
  std::vector<ZoomCalibration> zooms;  // on kDone
  std::optional<HeadRecord> head;      // on kDone, when the frames carried reported angles
  std::string head_error;              // on kDone without a head: why it could not be estimated
  // Seconds: wall_s, and in it motion_s (the head moving: the plan's pure motion time), settle_s,
  // grab_s, measure_s (the bootstrap's features and registrations), solve_s.
  nlohmann::json timing = nlohmann::json::object();
  calib::ImageSize image_size;
};

std::string_view ToString(JobOutcome::State s);

// Emits PROGRESS bodies ({"job", "stage", "step", "total", ...}); called from the job thread.
using EmitFn = std::function<void(nlohmann::json progress)>;

// Runs the job to completion on the calling thread.
JobOutcome RunRecalibration(const JobRequest& request, DeviceWorker& worker, const SolveFn& solve,
                            const std::atomic<bool>& cancel, const EmitFn& emit);

}  // namespace ptzcal::daemon
