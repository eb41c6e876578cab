// ptzcal_vision.so: the VisionModule (vision.h) over the daemon's vision and solver code
// (zoom_bootstrap.h, frame_solver.h, job_head.h, drift_monitor.h), which links OpenCV and Ceres.
#include "calib/vision/features.h"
#include "daemon/ptzcald/drift_monitor.h"
#include "daemon/ptzcald/frame_solver.h"
#include "daemon/ptzcald/job_head.h"
#include "daemon/ptzcald/vision.h"
#include "daemon/ptzcald/vision_features.h"
#include "daemon/ptzcald/zoom_bootstrap.h"
#include "drivers/common/image_cv.h"

namespace ptzcal::daemon {

namespace {

class OpenCvVisionModule final : public VisionModule {
 public:
  calib::Result<FeaturesHandle> BootstrapFeatures(const drivers::Image& grey) override {
    auto f = daemon::BootstrapFeatures(drivers::AsMat(grey));
    if (!f) return std::unexpected(f.error());
    return std::make_shared<const VisionFeatures>(VisionFeatures{std::move(*f)});
  }

  ProbeMeasurement MeasureProbe(const FeaturesHandle& from, const FeaturesHandle& to, calib::ImageSize size,
                                const Eigen::Vector2d& principal_point, double pan0_deg, double tilt0_deg,
                                double pan1_deg, double tilt1_deg) override {
    if (!from || !to) {
      ProbeMeasurement none;
      none.reason = "no features";
      return none;
    }
    return daemon::MeasureProbe(from->features, to->features, size, principal_point, pan0_deg, tilt0_deg, pan1_deg,
                                tilt1_deg);
  }

  ZoomStepMeasurement MeasureZoomStep(const FeaturesHandle& from, const FeaturesHandle& to, calib::ImageSize size,
                                      const calib::Intrinsics& from_intrinsics,
                                      const calib::Distortion& from_distortion) override {
    if (!from || !to) {
      ZoomStepMeasurement none;
      none.reason = "no features";
      return none;
    }
    return daemon::MeasureZoomStep(from->features, to->features, size, from_intrinsics, from_distortion);
  }

  Result<ZoomCalibration> Solve(const ZoomSolveInput& input, const RecalibrationSection& plan,
                                const std::atomic<bool>& cancel, const SolveProgress& progress) override {
    return solve_(input, plan, cancel, progress);
  }

  std::expected<JobHead, std::string> EstimateJobHead(const std::vector<JobSetting>& settings, calib::ImageSize size,
                                                      const RecalibrationSection& plan, double pan_sigma_deg,
                                                      double tilt_sigma_deg) override {
    return daemon::EstimateJobHead(settings, size, plan, pan_sigma_deg, tilt_sigma_deg);
  }

  std::expected<DriftMeasurement, std::string> MeasureDrift(const DriftInput& input) override {
    return daemon::MeasureDrift(input);
  }

 private:
  SolveFn solve_ = MakeFrameSolver();
};

}  // namespace
}  // namespace ptzcal::daemon

extern "C" __attribute__((visibility("default"))) ptzcal::daemon::VisionModule* ptzcal_vision_module_v1() {
  static_assert(std::is_same_v<decltype(ptzcal_vision_module_v1), ptzcal::daemon::VisionEntryFn>);
  static ptzcal::daemon::OpenCvVisionModule module;
  return &module;
}
