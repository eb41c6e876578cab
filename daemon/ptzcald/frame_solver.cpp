#include "daemon/ptzcald/frame_solver.h"

#include <algorithm>

#include "calib/imagecal/image_selfcal.h"
#include "daemon/ptzcald/errors.h"

namespace ptzcal::daemon {

SolveFn MakeFrameSolver() {
  return [](const ZoomSolveInput& input, const RecalibrationSection& plan, const std::atomic<bool>& cancel,
            const SolveProgress& progress) -> Result<ZoomCalibration> {
    std::vector<calib::ImageFrame> frames;
    for (size_t i = 0; i < input.frames.size(); ++i) {
      const CalibrationFrame& f = input.frames[i];
      if (input.head)  // true = scale x reported + offset (docs/bundle.md)
        frames.push_back({"pose" + std::to_string(i), f.grey, input.head->pan_scale * f.pan_deg,
                          input.head->tilt_scale * f.tilt_deg + input.head->tilt_offset_deg, 0});
      else
        frames.push_back({"pose" + std::to_string(i), f.grey, f.pan_deg, f.tilt_deg, 0});
    }
    calib::ImageSelfCalOptions o;
    o.distortion = *calib::ParseDistortionModel(plan.distortion);
    o.prior_sigma_deg = plan.prior_sigma_deg;
    o.estimate_encoder_scale = !input.head;
    o.cancelled = [&cancel] { return cancel.load(); };
    o.progress = progress;
    auto r = calib::SelfCalibrateFromImages(frames, o);
    if (!r) return std::unexpected(FromCalib(r.error()));
    const calib::RotatingBundleResult& b = r->bundle;
    for (const std::string& u : b.unobservable)
      if (u == "focal" || u == "fx" || u == "fy" || u == "principal_point")
        return MakeError(Errc::kPoorlyDetermined, "the poses leave " + u + " unobservable");
    ZoomCalibration z;
    z.zoom = input.zoom;
    z.zoom_raw = input.zoom_raw;
    z.intrinsics = b.intrinsics.at(0);
    z.distortion = b.distortion.at(0);
    if (!b.stddev.empty()) {
      const calib::IntrinsicsStddev& s = b.stddev[0];
      z.stddev = {s.fx.value_or(s.fy.value_or(0.0)), s.fy.value_or(s.fx.value_or(0.0)), s.skew.value_or(0.0),
                  s.cx.value_or(0.0), s.cy.value_or(0.0)};
    } else {
      return MakeError(Errc::kPoorlyDetermined, "no uncertainty could be computed for the result");
    }
    z.rms_px = b.rms_px;
    z.frames = static_cast<int>(r->bundle_frames.size());
    z.pan_scale = input.head ? input.head->pan_scale : b.encoder.pan_scale;
    z.tilt_scale = input.head ? input.head->tilt_scale : b.encoder.tilt_scale;
    if (b.priors_outvoted) {
      // The images win over the head's angles; the result stands, but say so in the log (the
      // caller validates the residual and the standard deviations).
    }
    return z;
  };
}

}  // namespace ptzcal::daemon
