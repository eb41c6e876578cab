#include "calib/geometry/two_view.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "calib/core/rotation.h"
#include "calib/geometry/conditioning.h"
#include "calib/geometry/hartley_rotating.h"
#include "calib/geometry/homography.h"
#include "calib/geometry/unobservable.h"

namespace ptzcal::calib {
namespace {

// An affine function m0 + m1 beta: every 2x2 minor of the pencil M + beta h1 h1^T is one.
struct Affine {
  double c0 = 0.0, c1 = 0.0;
  double At(double beta) const { return c0 + c1 * beta; }
};

double Minor(const Eigen::Matrix3d& c, int r0, int r1, int k0, int k1) {
  return c(r0, k0) * c(r1, k1) - c(r0, k1) * c(r1, k0);
}

// The minors Hartley's constraints need, for C = K K^T with K upper triangular:
//   E = C01 C22 - C02 C12 = k22^2 k01 k11   (zero skew: E = 0)
//   D = C11 C22 - C12^2  = k22^2 k11^2
//   F = C00 C22 - C02^2  = k22^2 (k00^2 + k01^2)
// so F D - E^2 - D^2 = k22^4 k11^2 (k00^2 - k11^2)   (square pixels: = 0).
struct Pencil {
  Eigen::Matrix3d m, n;
  Affine e, d, f;
  Eigen::Matrix3d At(double beta) const { return m + beta * n; }
};

Pencil MakePencil(const Eigen::Matrix3d& m, const Eigen::Matrix3d& n) {
  Pencil p{m, n, {}, {}, {}};
  const Eigen::Matrix3d c1 = m + n;
  auto affine = [&](int r0, int r1, int k0, int k1) {
    const double v0 = Minor(m, r0, r1, k0, k1);
    return Affine{v0, Minor(c1, r0, r1, k0, k1) - v0};
  };
  p.e = affine(0, 2, 1, 2);
  p.d = affine(1, 2, 1, 2);
  p.f = affine(0, 2, 0, 2);
  return p;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::abs(a.normalized().dot(b.normalized()));
  return RadToDeg(std::acos(std::clamp(c, 0.0, 1.0)));
}

// Square-pixel roots: q(beta) = F D - E^2 - D^2 = qa beta^2 + qb beta + qc.
std::vector<double> SquarePixelRoots(const Pencil& p) {
  const Affine e = p.e, d = p.d, f = p.f;
  const double qa = f.c1 * d.c1 - e.c1 * e.c1 - d.c1 * d.c1;
  const double qb = f.c0 * d.c1 + f.c1 * d.c0 - 2.0 * e.c0 * e.c1 - 2.0 * d.c0 * d.c1;
  const double qc = f.c0 * d.c0 - e.c0 * e.c0 - d.c0 * d.c0;
  const double scale = std::max({std::abs(qa), std::abs(qb), std::abs(qc)});
  std::vector<double> roots;
  if (!(scale > 0.0)) return roots;
  if (std::abs(qa) <= 1e-14 * scale) {
    if (std::abs(qb) > 1e-14 * scale) roots.push_back(-qc / qb);
    return roots;
  }
  const double disc = qb * qb - 4.0 * qa * qc;
  if (disc < 0.0) {
    // A double root pushed slightly complex by round-off or noise: keep the real part.
    if (disc > -1e-10 * qb * qb) roots.push_back(-qb / (2.0 * qa));
    return roots;
  }
  const double sq = std::sqrt(disc);
  const double qq = -0.5 * (qb + std::copysign(sq, qb));
  roots.push_back(qq / qa);
  if (qq != 0.0) roots.push_back(qc / qq);
  return roots;
}

}  // namespace

Result<TwoViewCalibration> CalibrateTwoView(const Eigen::Matrix3d& h_1_from_0,
                                            const TwoViewOptions& options) {
  if (options.image_size.width <= 0 || options.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  auto p_px = NormalizeDeterminant(h_1_from_0);
  if (!p_px) return std::unexpected(p_px.error());
  const Eigen::Matrix3d t = internal::ConditioningTransform(options.image_size);
  const Eigen::Matrix3d t_inv = t.inverse();
  const Eigen::Matrix3d p = t * (*p_px) * t_inv;

  TwoViewCalibration out;
  const double cos_theta = std::clamp(0.5 * (p.trace() - 1.0), -1.0, 1.0);
  const double theta = std::acos(cos_theta);
  out.rotation_angle_deg = RadToDeg(theta);
  if (out.rotation_angle_deg < options.min_rotation_deg)
    return MakeError(Errc::kDegenerateMotion,
                     "the two frames are identical up to noise (rotation " +
                         std::to_string(out.rotation_angle_deg) +
                         " deg): no intrinsic parameter is observable");
  if (out.rotation_angle_deg > 180.0 - options.min_rotation_deg)
    return MakeError(Errc::kDegenerateMotion,
                     "the rotation is through 180 deg: the eigen-structure does not fix K "
                     "(Hartley Section 12)");
  const double s = std::sin(theta);

  // Eq 5: (P - I) h1 = 0; eq 6: [P - cI, -sI; sI, P - cI] (h2; h3) = 0. Least squares by SVD.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd1(p - Eigen::Matrix3d::Identity(),
                                               Eigen::ComputeFullV);
  const Eigen::Vector3d h1 = svd1.matrixV().col(2);
  Eigen::Matrix<double, 6, 6> a6;
  const Eigen::Matrix3d pc = p - cos_theta * Eigen::Matrix3d::Identity();
  a6 << pc, -s * Eigen::Matrix3d::Identity(), s * Eigen::Matrix3d::Identity(), pc;
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd6(a6, Eigen::ComputeFullV);
  const Eigen::Matrix<double, 6, 1> h23 = svd6.matrixV().col(5);
  const Eigen::Vector3d h2 = h23.head<3>(), h3 = h23.tail<3>();
  Eigen::Matrix3d m = h2 * h2.transpose() + h3 * h3.transpose();
  m /= m.norm();
  const Eigen::Matrix3d n = h1 * h1.transpose();  // |h1| = 1
  const Pencil pencil = MakePencil(m, n);

  // A family member K(beta) (conditioned coordinates), or nullopt when C(beta) is not PD.
  auto k_at = [&](double beta) -> std::optional<Eigen::Matrix3d> {
    if (!(beta > 0.0) || !std::isfinite(beta)) return std::nullopt;
    auto k = UpperCholesky(pencil.At(beta));
    if (!k) return std::nullopt;
    return *k;
  };
  auto skew_px = [&](const Eigen::Matrix3d& kc) {
    const Eigen::Matrix3d k = t_inv * kc;
    return std::abs(k(0, 1) / k(2, 2));
  };
  auto best_square_pixel = [&]() -> std::optional<Eigen::Matrix3d> {
    std::optional<Eigen::Matrix3d> best;
    for (double beta : SquarePixelRoots(pencil)) {
      auto k = k_at(beta);
      if (k && (!best || skew_px(*k) < skew_px(*best))) best = k;
    }
    return best;
  };

  // The axis of rotation in camera coordinates is K^-1 h1 for every member of the family in
  // the exceptional cases, so a provisional member classifies the motion.
  auto axis_of = [&](const Eigen::Matrix3d& kc) {
    Eigen::Vector3d ax = kc.inverse() * h1;
    ax.normalize();
    if (ax.z() < 0.0 || (ax.z() == 0.0 && ax.x() + ax.y() < 0.0)) ax = -ax;
    return ax;
  };
  const double tol = options.exceptional_axis_tol_deg;
  const bool zero_skew = options.constraint == TwoViewConstraint::kZeroSkew;

  std::optional<Eigen::Matrix3d> provisional = k_at(1.0);
  if (!provisional)
    return MakeError(Errc::kNotPositiveDefinite,
                     "the homography is too far from a conjugate rotation: no positive-definite "
                     "K K^T in its family");
  const Eigen::Vector3d axis0 = axis_of(*provisional);
  const bool about_x = AngleDeg(axis0, Eigen::Vector3d::UnitX()) < tol;
  const bool about_y = AngleDeg(axis0, Eigen::Vector3d::UnitY()) < tol;
  const bool about_z = AngleDeg(axis0, Eigen::Vector3d::UnitZ()) < tol;

  std::optional<Eigen::Matrix3d> kc;
  if (about_z) {
    // K diag(a, a, 1) fits for every a: report a representative (see docs/geometry.md).
    out.unobservable = {std::string(unobservable::kFocal), std::string(unobservable::kFx),
                        std::string(unobservable::kFy), std::string(unobservable::kSkew)};
    // Every member has the same principal point and fx / fy; a constraint root would be
    // round-off (the square-pixel quadratic vanishes identically), so keep the provisional one.
    kc = provisional;
  } else if (zero_skew && (about_x || about_y)) {
    // Skew is the same for the whole family: the zero-skew constraint cannot fix the free
    // magnification. The representative has square pixels.
    out.unobservable = {std::string(about_x ? unobservable::kFx : unobservable::kFy)};
    kc = best_square_pixel();
    if (!kc) kc = provisional;
  } else if (zero_skew) {
    const Affine e = pencil.e;
    if (!(std::abs(e.c1) > 0.0))
      return MakeError(Errc::kDegenerateMotion, "the zero-skew constraint does not fix K");
    kc = k_at(-e.c0 / e.c1);
    if (!kc)
      return MakeError(Errc::kNotPositiveDefinite,
                       "the zero-skew solution (eq 8) has no positive alpha^2: the homography "
                       "is too far from a conjugate rotation, or the skew is not zero");
  } else {
    kc = best_square_pixel();
    if (!kc)
      return MakeError(Errc::kDegenerateMotion,
                       "the square-pixel quadratic has no admissible root (alpha^2 > 0 with "
                       "K K^T positive definite)");
  }

  const Eigen::Matrix3d k = t_inv * (*kc);
  out.intrinsics = Intrinsics::FromK(k / k(2, 2));
  if (!out.intrinsics.IsFinite())
    return MakeError(Errc::kNonFinite, "the calibration matrix is not finite");
  const Eigen::Matrix3d rot = internal::NearestRotation(kc->inverse() * p * (*kc));
  out.ref_from_cam = {Eigen::Matrix3d::Identity(), rot.transpose()};
  // The axis of ref_from_cam[1] with its angle in [0, pi] (the sign of h1 is arbitrary).
  out.axis_in_cam = Eigen::AngleAxisd(rot.transpose()).axis();
  // Distance (sine) of the axis from the nearest axis the constraint cannot cope with.
  const double sin_z = std::sqrt(std::max(0.0, 1.0 - out.axis_in_cam.z() * out.axis_in_cam.z()));
  double cond = sin_z;
  if (zero_skew) {
    cond = std::min({cond, std::sqrt(std::max(0.0, 1.0 - out.axis_in_cam.x() * out.axis_in_cam.x())),
                     std::sqrt(std::max(0.0, 1.0 - out.axis_in_cam.y() * out.axis_in_cam.y()))});
  }
  out.conditioning = cond;
  return out;
}

}  // namespace ptzcal::calib
