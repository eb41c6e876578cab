#include "daemon/ptzcald/frame_solver.h"

#include <algorithm>
#include <map>

#include "calib/imagecal/image_selfcal.h"
#include "daemon/core/log.h"
#include "daemon/ptzcald/errors.h"
#include "daemon/ptzcald/vision_features.h"
#include "drivers/common/image_cv.h"

namespace ptzcal::daemon {
namespace {
PTZCAL_LOG_CATEGORY(kLog, "FrameSolver");
}  // namespace

calib::ImageSelfCalOptions FrameSolverOptions(const ZoomSolveInput& input, const RecalibrationSection& plan) {
  calib::ImageSelfCalOptions o;
  if (auto d = calib::ParseDistortionModel(plan.distortion)) o.solve.distortion = *d;
  o.solve.prior_sigma_deg = plan.prior_sigma_deg;
  // A head record already corrects the angles (FrameSolverFrames); otherwise the scales are measured.
  o.solve.estimate_encoder_scale = !input.head;
  if (plan.principal_point_sigma_px > 0.0) o.solve.principal_point_sigma_px = plan.principal_point_sigma_px;
  // Where the zoom chain measured the principal point, that measurement is the prior; the image
  // centre's only acts where neither the rotations nor the zoom chain pin it.
  if (const auto& pp = input.principal_point_prior) {
    o.solve.principal_point_prior_px = pp->centre_px;
    o.solve.principal_point_sigma_px = pp->sd_px.maxCoeff();
  }
  return o;
}

std::vector<calib::ImageFrame> FrameSolverFrames(const ZoomSolveInput& input) {
  std::vector<calib::ImageFrame> frames;
  for (size_t i = 0; i < input.frames.size(); ++i) {
    const CalibrationFrame& f = input.frames[i];
    calib::ImageFrame frame;
    frame.id = "pose" + std::to_string(i);
    frame.grey = drivers::AsMat(f.grey);
    if (input.head) {  // true = scale x reported + offset (docs/bundle.md)
      frame.pan_deg = input.head->pan_scale * f.pan_deg;
      frame.tilt_deg = input.head->tilt_scale * f.tilt_deg + input.head->tilt_offset_deg;
    } else {
      frame.pan_deg = f.pan_deg;
      frame.tilt_deg = f.tilt_deg;
    }
    if (f.features)  // the handle's own features, kept alive by it
      frame.features = std::shared_ptr<const calib::vision::Features>(f.features, &f.features->features);
    frames.push_back(std::move(frame));
  }
  return frames;
}

Result<ZoomCalibration> ZoomCalibrationFromResult(const ZoomSolveInput& input, const calib::ImageSelfCalResult& r) {
  const calib::io::ProblemResult& pr = r.result;
  if (!pr.ok) return MakeError(Errc::kPoorlyDetermined, pr.error);
  // A solve that stopped without converging is not a calibration, however good it looks.
  if (!pr.converged)
    return MakeError(Errc::kNotConverged, "the solver did not converge: " + pr.termination.value_or(""));
  for (const std::string& u : pr.unobservable)
    if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point")
      return MakeError(Errc::kPoorlyDetermined, "the poses leave " + u + " unobservable");
  if (pr.frames.empty() || !r.bundle) return MakeError(Errc::kPoorlyDetermined, "the solve ended before the bundle");
  const calib::io::FrameResult& ref = pr.frames[0];
  if (!ref.stddev) return MakeError(Errc::kPoorlyDetermined, "no uncertainty could be computed for the result");
  ZoomCalibration z;
  z.zoom = input.zoom;
  z.zoom_raw = input.zoom_raw;
  z.intrinsics = ref.intrinsics;
  z.distortion = ref.distortion ? *ref.distortion : pr.distortion.value_or(calib::Distortion{});
  const calib::io::IntrinsicsStddev& s = *ref.stddev;
  z.stddev = {s.fx.value_or(s.fy.value_or(0.0)), s.fy.value_or(s.fx.value_or(0.0)), s.skew.value_or(0.0),
              s.cx.value_or(0.0), s.cy.value_or(0.0)};
  // The tracks the bundle used, in input frame indices (for the joint head estimate).
  if (input.tracks_out) *input.tracks_out = r.observations;
  z.rms_px = r.bundle->rms_px;
  z.frames = static_cast<int>(pr.frames.size());
  z.pan_scale = input.head ? input.head->pan_scale : r.bundle->encoder.pan_scale;
  z.tilt_scale = input.head ? input.head->tilt_scale : r.bundle->encoder.tilt_scale;
  return z;
}

SolveFn MakeFrameSolver() {
  return [](const ZoomSolveInput& input, const RecalibrationSection& plan, const std::atomic<bool>& cancel,
            const SolveProgress& progress) -> Result<ZoomCalibration> {
    const std::vector<calib::ImageFrame> frames = FrameSolverFrames(input);
    calib::ImageSelfCalOptions o = FrameSolverOptions(input, plan);
    o.cancelled = [&cancel] { return cancel.load(); };
    o.progress = progress;
    auto r = calib::SelfCalibrateFromImages(frames, o);
    if (!r) return std::unexpected(FromCalib(r.error()));
    const calib::ImageSelfCalTiming& t = r->timing;
    PTZCAL_LOG(kLog, kInfo) << "zoom " << input.zoom << ": " << frames.size() << " frames, wall s: features " << t.detect_s
                            << ", matching " << t.match_s << ", homographies " << t.homography_s << ", solve " << t.solve_s;
    return ZoomCalibrationFromResult(input, *r);
  };
}

}  // namespace ptzcal::daemon
