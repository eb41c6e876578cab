#include "calib/pantilt/pan_tilt_closed_form.h"

#include <cmath>
#include <string>
#include <vector>

#include "calib/pantilt/pan_tilt_internal.h"

namespace ptzcal::calib {
namespace {

double Sign(double x) { return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0); }

// Eq 15 for a given f0 (centred coordinates, any scale of H).
double FkFromEq15(const Eigen::Matrix3d& h, double f0) {
  const double f0_sq = f0 * f0;
  const double den = f0_sq * (h(2, 0) * h(2, 0) + h(2, 1) * h(2, 1)) + h(2, 2) * h(2, 2);
  const double num1 = f0_sq * (h(0, 0) * h(0, 0) + h(0, 1) * h(0, 1)) + h(0, 2) * h(0, 2);
  const double num2 = f0_sq * (h(1, 0) * h(1, 0) + h(1, 1) * h(1, 1)) + h(1, 2) * h(1, 2);
  return 0.5 * (std::sqrt(num1 / den) + std::sqrt(num2 / den));
}

}  // namespace

Result<PanTiltCalibration> internal::PanTiltClosedFormImpl(const Eigen::Matrix3d& h_in,
                                                           const PanTiltClosedFormOptions& options,
                                                           bool force_zoom) {
  if (!h_in.allFinite()) return MakeError(Errc::kNonFinite, "homography has NaN or infinity");
  if (!(options.nominal_f0_px > 0.0) || !std::isfinite(options.nominal_f0_px))
    return MakeError(Errc::kInvalidArgument, "nominal_f0_px must be positive and finite");
  const double max_abs = h_in.cwiseAbs().maxCoeff();
  if (max_abs == 0.0) return MakeError(Errc::kDegenerateInput, "homography is zero");
  // Every formula of eqs 12-15 is invariant to the scale of H; dividing by the largest entry
  // keeps the products below away from overflow.
  const Eigen::Matrix3d h = h_in / max_abs;
  if (h.determinant() == 0.0) return MakeError(Errc::kDegenerateInput, "homography is singular");
  if (h(2, 2) == 0.0 || h(1, 1) == 0.0 || h(0, 0) == 0.0)
    return MakeError(Errc::kDegenerateInput,
                     "h11, h22 or h33 is zero: not a pan-tilt homography with |angles| < 90 deg");

  PanTiltCalibration out;
  // Eqs 12 and 13; sign(0) = 0 so that a rotation about a single axis gives exactly 0 for the
  // other angle (the printed h/|h| would be 0/0).
  out.alpha_rad = Sign(h(1, 2) * h(2, 2)) *
                  std::atan(std::sqrt(std::abs(h(1, 2) * h(2, 1) / (h(1, 1) * h(2, 2)))));
  out.beta_rad = -Sign(h(0, 2) * h(2, 2)) *
                 std::atan(std::sqrt(std::abs(h(0, 2) * h(2, 0) / (h(0, 0) * h(2, 2)))));
  out.ref_from_cam = KimHongToOrientation(out.alpha_rad, out.beta_rad);
  out.angles = PanTiltRollFromOrientation(out.ref_from_cam);

  const bool zoom = force_zoom || (std::abs(out.alpha_rad) < options.min_rotation_rad &&
                                   std::abs(out.beta_rad) < options.min_rotation_rad);
  if (zoom) {
    // Kim-Hong: "let f0 be an arbitrary nonzero constant and fk is determined from eqn. 15".
    out.focal_observable = false;
    out.f0_formula = KimHongF0Formula::kNone;
    out.f0_px = options.nominal_f0_px;
    out.fk_px = FkFromEq15(h, out.f0_px);
    out.focal_ratio = out.fk_px / out.f0_px;
    if (!std::isfinite(out.focal_ratio) || !(out.focal_ratio > 0.0))
      return MakeError(Errc::kNotPositiveDefinite, "focal ratio from eq 15 is not positive");
    return out;
  }

  // Eq 14.
  double num = 0.0;
  double den = 0.0;
  if (std::abs(out.alpha_rad) <= std::abs(out.beta_rad)) {
    out.f0_formula = KimHongF0Formula::kH13H31;
    num = h(0, 2) * h(2, 2);
    den = h(0, 0) * h(2, 0) + h(0, 1) * h(2, 1);
  } else {
    out.f0_formula = KimHongF0Formula::kH23H32;
    num = h(1, 2) * h(2, 2);
    den = h(1, 0) * h(2, 0) + h(1, 1) * h(2, 1);
  }
  if (den == 0.0)
    return MakeError(Errc::kDegenerateMotion, "eq 14 denominator is zero: f0 has no solution");
  const double f0 = std::sqrt(std::abs(num / den));
  const double fk = FkFromEq15(h, f0);
  if (!std::isfinite(f0) || !std::isfinite(fk) || !(f0 > 0.0) || !(fk > 0.0))
    return MakeError(Errc::kNotPositiveDefinite,
                     "f0 or fk from eqs 14-15 is not a positive finite number (H^T passed?)");
  out.f0_px = f0;
  out.fk_px = fk;
  out.focal_ratio = fk / f0;
  out.focal_observable = true;

  // Distance from the eq 11 family, in the frame where an exact H is a rotation.
  Eigen::Matrix3d m = h;
  m.row(0) /= fk;
  m.row(1) /= fk;
  m.col(0) *= f0;
  m.col(1) *= f0;
  const double det = m.determinant();
  if (!std::isfinite(det) || det == 0.0)
    return MakeError(Errc::kDegenerateInput, "conditioned homography is singular");
  m /= std::cbrt(det);
  const Eigen::Matrix3d r_model = RotY(-out.beta_rad) * RotX(-out.alpha_rad);
  out.structure_error = (m - r_model).norm();
  if (!std::isfinite(out.structure_error))
    return MakeError(Errc::kNonFinite, "structure check produced a non-finite value");
  if (out.structure_error > options.max_structure_error)
    return MakeError(Errc::kDegenerateInput,
                     "homography is not of the pan-tilt form of Kim-Hong eq 11 (structure error " +
                         std::to_string(out.structure_error) +
                         "): is it H^-1 (image k to reference) or H^T, or is there roll?");
  return out;
}

Eigen::Matrix3d KimHongHomography(double f0_px, double fk_px, double alpha_rad, double beta_rad) {
  const Eigen::Matrix3d k0_inv = Eigen::Vector3d(1.0 / f0_px, 1.0 / f0_px, 1.0).asDiagonal();
  const Eigen::Matrix3d kk = Eigen::Vector3d(fk_px, fk_px, 1.0).asDiagonal();
  return kk * RotY(-beta_rad) * RotX(-alpha_rad) * k0_inv;
}

Result<PanTiltCalibration> PanTiltFromHomography(const Eigen::Matrix3d& k_from_0_centred,
                                                 const PanTiltClosedFormOptions& options) {
  return internal::PanTiltClosedFormImpl(k_from_0_centred, options, /*force_zoom=*/false);
}

}  // namespace ptzcal::calib
