// Zoom model: the intrinsics and distortion of a zoom lens as smooth functions of the raw zoom
// position, fitted from every zoom setting that was calibrated, so that a calibration can be
// served for any zoom position (docs/protocol.md, `calibration --zoom`).
//
// Each parameter is interpolated with a monotone piecewise-cubic Hermite interpolant (Fritsch &
// Carlson): C1, exact at the calibrated settings, and monotone wherever the data are, so a focal
// length that grows with zoom never dips between two settings (a polynomial fit through four
// settings can). The focal length is interpolated in log space, where a zoom lens is close to
// linear in the motor position. Outside the calibrated range the model holds the end values and
// says it is extrapolating. Uncertainty is interpolated the same way from the settings'
// standard deviations, plus the end setting's when extrapolating.
#pragma once

#include <optional>
#include <vector>

#include "calib/core/camera_model.h"
#include "calib/core/distortion.h"
#include "calib/core/error.h"

namespace ptzcal::calib {

// Fritsch-Carlson monotone cubic through (x_i, y_i), x strictly increasing.
class MonotoneCubic {
 public:
  static Result<MonotoneCubic> Fit(std::vector<double> x, std::vector<double> y);
  double operator()(double x) const;
  double min_x() const { return x_.front(); }
  double max_x() const { return x_.back(); }

 private:
  std::vector<double> x_, y_, m_;  // knots, values, slopes
};

struct ZoomSetting {
  double zoom_raw = 0.0;
  Intrinsics intrinsics;
  Distortion distortion;
  Intrinsics stddev;  // per-parameter standard deviations (0 where unknown or fixed)
};

struct ZoomModelQuery {
  Intrinsics intrinsics;
  Distortion distortion;
  Intrinsics stddev;
  bool extrapolated = false;
};

class ZoomModel {
 public:
  // At least one setting; zoom_raw values distinct; all with the same distortion model (the
  // coefficients are interpolated one by one, and r2 of the piecewise model too).
  static Result<ZoomModel> Fit(std::vector<ZoomSetting> settings);

  ZoomModelQuery At(double zoom_raw) const;
  const std::vector<ZoomSetting>& settings() const { return settings_; }

 private:
  std::vector<ZoomSetting> settings_;
  // log fx, log fy, skew, cx, cy, coeffs..., r2 and the same for stddevs.
  std::vector<MonotoneCubic> value_curves_;
  std::vector<MonotoneCubic> stddev_curves_;
};

}  // namespace ptzcal::calib
