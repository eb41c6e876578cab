// Shared checks of the image self-calibration tests: random sets as the targets
// draws them, and the distortion-curve error.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>

#include "calib/core/distortion.h"
#include "calib/imagecal/synthetic_sets.h"

namespace ptzcal::calib::testing_imagecal {

struct RandomSetDraw {
  SyntheticSetOptions options;
  double focal_px = 0.0;
};

// 640x480, 3x3 grid, offsets 30-60% of the field of view, focal 600-1500 px, principal point off
// centre by up to 20 px, k1 of model (6) in [-0.3, 0.1], sensor noise sigma 2.
inline RandomSetDraw DrawRandomSet(std::mt19937_64& rng, uint64_t seed) {
  std::uniform_real_distribution<double> focal(600.0, 1500.0), off(0.3, 0.6), pp(-20.0, 20.0),
      angle(0.0, 2.0 * std::numbers::pi), k1(-0.3, 0.1);
  RandomSetDraw d;
  d.focal_px = focal(rng);
  const double a = angle(rng), rad = std::abs(pp(rng));
  SyntheticZoomSetting s;
  s.intrinsics = Intrinsics::SquarePixels(d.focal_px, 320.0 + rad * std::cos(a), 240.0 + rad * std::sin(a));
  s.distortion = Distortion::Identity(DistortionModel::kPoly);
  s.distortion.coeffs[0] = k1(rng);
  s.offsets_fov = GridOffsets(off(rng), off(rng));
  d.options.settings = {s};
  d.options.noise_sigma = 2.0;
  d.options.seed = seed;
  return d;
}

// Largest difference, over undistorted pixel radii from 0 to the farthest image corner, of the
// radial distortion displacement (pixels) of two cameras, each with its own focal length.
inline double DistortionCurveErrorPx(const Intrinsics& k_true, const Distortion& d_true, const Intrinsics& k_est,
                                     const Distortion& d_est, const ImageSize& size) {
  const double corner = std::hypot(std::max(k_true.cx, size.width - k_true.cx), std::max(k_true.cy, size.height - k_true.cy));
  double worst = 0.0;
  for (int i = 0; i <= 200; ++i) {
    const double rho = corner * i / 200.0;
    const double rt = rho / k_true.fx, re = rho / k_est.fx;
    const double disp_t = rho * (RadialFactor(d_true.model, d_true.coeffs.data(), rt, d_true.r2) - 1.0);
    const double disp_e = rho * (RadialFactor(d_est.model, d_est.coeffs.data(), re, d_est.r2) - 1.0);
    worst = std::max(worst, std::abs(disp_t - disp_e));
  }
  return worst;
}

}  // namespace ptzcal::calib::testing_imagecal
