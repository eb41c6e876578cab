// The vision and solver code ptzcald needs (the recalibration job's features, bootstrap
// measurements and solves, the head estimate, the drift monitor's image check), behind one small
// interface implemented by the shared module ptzcal_vision.so (vision_module.cpp). The module
// links OpenCV and Ceres; ptzcald does not, and loads it with dlopen at the first use (Vision()),
// so that an idle daemon neither maps nor relocates those libraries (docs/daemon.md, "The vision
// module"). Only plain types cross the boundary: drivers::Image, Eigen, the daemon's records, and
// an opaque handle for a frame's features.
#pragma once

#include <Eigen/Core>

#include <atomic>
#include <functional>
#include <expected>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calib/bundle/rotating_bundle.h"
#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"
#include "daemon/core/calibration_record.h"
#include "daemon/core/config.h"
#include "daemon/core/error.h"
#include "drivers/common/image.h"
#include "drivers/ptz_driver.h"

namespace ptzcal::daemon {

struct ZoomSolveInput;  // recalibration_job.h
using SolveProgress = std::function<void(const std::string& stage, int step, int total)>;

// A frame's features (calib::vision::Features inside the module); copied and destroyed here,
// made and read only there.
struct VisionFeatures;
using FeaturesHandle = std::shared_ptr<const VisionFeatures>;

// zoom_bootstrap.h: a pure pan or tilt probe.
struct ProbeMeasurement {
  bool registered = false;
  std::string reason;            // why not, when !registered
  int inliers = 0;
  Eigen::Vector2d motion_px = Eigen::Vector2d::Zero();  // image motion of the principal point
  double motion_fraction = 0.0;  // |motion| over the frame's extent along it
  std::optional<double> focal_px;              // motion over the reported angles' prediction
  std::optional<double> closed_form_focal_px;  // Kim-Hong f0, when the rotation reveals it
};

// zoom_bootstrap.h: a zoom step with the head still.
struct ZoomStepMeasurement {
  bool registered = false;
  std::string reason;
  int inliers = 0;
  double focal_ratio = 1.0;                                    // s = f(to) / f(from)
  // The fit's translation t: x_to = s x_from + t with x_from undistorted, t = c_to - s c_from for
  // principal points c. map_sd_px: the per-axis sd of the fitted map's value s p + t at a point p
  // near the principal point, i.e. what the step adds to the uncertainty of the principal point it
  // carries from `from` to `to` (from the fit's residuals, see MeasureZoomStep).
  Eigen::Vector2d translation_px = Eigen::Vector2d::Zero();
  Eigen::Vector2d map_sd_px = Eigen::Vector2d::Zero();
  // The zoom centre t / (1 - s), the map's fixed point: the principal point of a lens whose
  // principal point does not move with zoom. nullopt when s is too close to 1 to locate it.
  std::optional<Eigen::Vector2d> zoom_centre_px;
  // t + s c_from: the principal point at `to` given the one at `from` (exact whatever the lens
  // does with its centre; an error e at `from` becomes s e here).
  Eigen::Vector2d principal_point = Eigen::Vector2d::Zero();
  double rms_px = 0.0;                                          // of the pure-zoom fit
};

// drift_monitor.h.
struct DriftInput {
  drivers::Image before, after;  // 8-bit grey
  drivers::PtzPosition position_before, position_after;
  ZoomCalibration calibration;  // at the zoom of both frames (intrinsics, distortion, encoder scales)
  // The record's head, when it has one: the orientations then come from the whole head model
  // (calib/head/head_model.h), not the encoder scales alone.
  std::optional<calib::HeadGeometry> head;
};

struct DriftMeasurement {
  double disagreement_px = 0.0;  // RMS over the inlier matches
  int matches = 0;               // inlier matches it is computed from
};

// job_head.h.
struct JobSetting {
  ZoomCalibration calibration;                        // as solved on its own
  std::vector<std::pair<double, double>> reported;    // per frame: pan_deg, tilt_deg
  std::vector<calib::BundleObservation> tracks;       // frame: index into `reported`
  // The zoom chain from the setting before this one (its groups are set by EstimateJobHead).
  std::optional<calib::PrincipalPointLink> link_from_previous;
};

struct JobHead {
  HeadRecord head;
  std::vector<ZoomCalibration> zooms;  // the settings re-solved with the head in the model
  double pixel_noise_px = 0.0;
};

// What the module does; each entry point is the function of the header named beside it.
class VisionModule {
 public:
  virtual ~VisionModule() = default;
  // zoom_bootstrap.h BootstrapFeatures.
  virtual calib::Result<FeaturesHandle> BootstrapFeatures(const drivers::Image& grey) = 0;
  // zoom_bootstrap.h MeasureProbe.
  virtual ProbeMeasurement MeasureProbe(const FeaturesHandle& from, const FeaturesHandle& to, calib::ImageSize size,
                                        const Eigen::Vector2d& principal_point, double pan0_deg, double tilt0_deg,
                                        double pan1_deg, double tilt1_deg) = 0;
  // zoom_bootstrap.h MeasureZoomStep.
  virtual ZoomStepMeasurement MeasureZoomStep(const FeaturesHandle& from, const FeaturesHandle& to,
                                              calib::ImageSize size, const calib::Intrinsics& from_intrinsics,
                                              const calib::Distortion& from_distortion) = 0;
  // frame_solver.h MakeFrameSolver()'s SolveFn.
  virtual Result<ZoomCalibration> Solve(const ZoomSolveInput& input, const RecalibrationSection& plan,
                                        const std::atomic<bool>& cancel, const SolveProgress& progress) = 0;
  // job_head.h EstimateJobHead.
  virtual std::expected<JobHead, std::string> EstimateJobHead(const std::vector<JobSetting>& settings,
                                                              calib::ImageSize size, const RecalibrationSection& plan,
                                                              double pan_sigma_deg, double tilt_sigma_deg) = 0;
  // drift_monitor.h MeasureDrift.
  virtual std::expected<DriftMeasurement, std::string> MeasureDrift(const DriftInput& input) = 0;
};

// The module file and its entry point; the version in the name changes with anything above.
inline constexpr const char* kVisionModule = "ptzcal_vision.so";
inline constexpr const char* kVisionEntry = "ptzcal_vision_module_v1";
// Returns the process's module object (owned by the module, never freed).
using VisionEntryFn = VisionModule*();

// The module, loaded at the first call (thread-safe); later calls return the same object, or the
// same error: "vision module: cannot load ..." with the paths tried (PTZCAL_MODULE_DIR overrides
// where it is looked for, base/module_loader.h).
std::expected<VisionModule*, std::string> Vision();

}  // namespace ptzcal::daemon
