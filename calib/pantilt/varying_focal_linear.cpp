#include "calib/pantilt/varying_focal_linear.h"

#include <cmath>

namespace ptzcal::calib {

Result<VaryingFocalCalibration> VaryingFocalFromHomography(const Eigen::Matrix3d& k_from_0_centred,
                                                           const VaryingFocalOptions& options) {
  if (!k_from_0_centred.allFinite())
    return MakeError(Errc::kNonFinite, "homography has NaN or infinity");
  const double s = options.conditioning_scale_px;
  if (!std::isfinite(s) || !(s > 0.0))
    return MakeError(Errc::kInvalidArgument, "conditioning_scale_px must be positive and finite");

  // Coordinates x_c = x / s: H_c = T H T^-1 with T = diag(1/s, 1/s, 1).
  Eigen::Matrix3d h = k_from_0_centred;
  h(0, 2) /= s;
  h(1, 2) /= s;
  h(2, 0) *= s;
  h(2, 1) *= s;
  const double max_abs = h.cwiseAbs().maxCoeff();
  if (max_abs == 0.0 || h.determinant() == 0.0)
    return MakeError(Errc::kDegenerateInput, "homography is singular");
  h /= max_abs;

  // Eqs 5-7: a_i f0^2 = b_i, solved together in least squares.
  const Eigen::Vector3d a(h(0, 0) * h(1, 0) + h(0, 1) * h(1, 1),
                          h(0, 0) * h(2, 0) + h(0, 1) * h(2, 1),
                          h(1, 0) * h(2, 0) + h(1, 1) * h(2, 1));
  const Eigen::Vector3d b(-h(0, 2) * h(1, 2), -h(0, 2) * h(2, 2), -h(1, 2) * h(2, 2));
  const double aa = a.squaredNorm();
  if (aa == 0.0)
    return MakeError(Errc::kDegenerateMotion,
                     "eqs 5-7 read 0 = 0 (pure zoom): f0 cannot be estimated");
  const double f0_sq = a.dot(b) / aa;
  if (!(f0_sq > 0.0) || !std::isfinite(f0_sq))
    return MakeError(Errc::kDegenerateMotion, "f0^2 <= 0 from eqs 5-7");

  // Eqs 8 and 9.
  const double den = f0_sq * (h(2, 0) * h(2, 0) + h(2, 1) * h(2, 1)) + h(2, 2) * h(2, 2);
  const double fk_sq8 = (f0_sq * (h(0, 0) * h(0, 0) + h(0, 1) * h(0, 1)) + h(0, 2) * h(0, 2)) / den;
  const double fk_sq9 = (f0_sq * (h(1, 0) * h(1, 0) + h(1, 1) * h(1, 1)) + h(1, 2) * h(1, 2)) / den;
  const double fk_sq = 0.5 * (fk_sq8 + fk_sq9);
  if (!(fk_sq > 0.0) || !std::isfinite(fk_sq))
    return MakeError(Errc::kDegenerateMotion, "fk^2 <= 0 from eqs 8-9");
  const double f0 = std::sqrt(f0_sq);
  const double fk = std::sqrt(fk_sq);

  // Eq 10 in the conditioned frame (R does not depend on the coordinate scale).
  Eigen::Matrix3d r = h;
  r.row(0) /= fk;
  r.row(1) /= fk;
  r.col(0) *= f0;
  r.col(1) *= f0;
  const double det = r.determinant();
  if (!std::isfinite(det) || det == 0.0)
    return MakeError(Errc::kDegenerateMotion, "eq 10 matrix is singular");
  r /= std::cbrt(det);
  // R = R_y(-beta) R_x(-alpha): R(1,2) = sin(alpha), R(2,0) = sin(beta).
  if (!(std::abs(r(1, 2)) <= 1.0) || !(std::abs(r(2, 0)) <= 1.0))
    return MakeError(Errc::kDegenerateMotion,
                     "asin argument outside [-1, 1] when reading the angles from eq 10");

  VaryingFocalCalibration out;
  out.f0_px = f0 * s;
  out.fk_px = fk * s;
  out.focal_ratio = fk / f0;
  out.alpha_rad = std::asin(r(1, 2));
  out.beta_rad = std::asin(r(2, 0));
  out.k_from_ref = r;
  out.ref_from_cam = KimHongToOrientation(out.alpha_rad, out.beta_rad);
  out.angles = PanTiltRollFromOrientation(out.ref_from_cam);
  return out;
}

}  // namespace ptzcal::calib
