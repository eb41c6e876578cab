// Ceres cost pieces of the head model (head_model.h) for the rotating bundle: the prior that ties
// each frame's true encoder readings to what the head reported. The reprojection through the head
// (HeadBaseFromCam inside the bundle's projection) is in calib/bundle/bundle_costs.h.
#pragma once

#include <ceres/ceres.h>

namespace ptzcal::calib::head_internal {

// A frame's encoder readings (pan, tilt; radians, reported units) against the reported values:
// residuals (reading - reported) / sigma * weight. `weight` puts the prior on the scale of the
// reprojection residuals (their noise in pixels), so that a covariance scaled by the residual
// variance gives the prior its information 1 / sigma^2. Block: reading[2].
struct EncoderReadingPrior {
  EncoderReadingPrior(double reported_pan_rad, double reported_tilt_rad, double pan_sigma_rad, double tilt_sigma_rad,
                      double weight)
      : pan_(reported_pan_rad), tilt_(reported_tilt_rad), pan_w_(weight / pan_sigma_rad), tilt_w_(weight / tilt_sigma_rad) {}

  template <typename T>
  bool operator()(const T* reading, T* residual) const {
    residual[0] = (reading[0] - T(pan_)) * T(pan_w_);
    residual[1] = (reading[1] - T(tilt_)) * T(tilt_w_);
    return true;
  }

  static ceres::CostFunction* Create(double reported_pan_rad, double reported_tilt_rad, double pan_sigma_rad,
                                     double tilt_sigma_rad, double weight) {
    return new ceres::AutoDiffCostFunction<EncoderReadingPrior, 2, 2>(
        new EncoderReadingPrior(reported_pan_rad, reported_tilt_rad, pan_sigma_rad, tilt_sigma_rad, weight));
  }

  double pan_, tilt_, pan_w_, tilt_w_;
};

}  // namespace ptzcal::calib::head_internal
