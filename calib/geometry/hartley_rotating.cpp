#include "calib/geometry/hartley_rotating.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include "calib/core/rotation.h"
#include "calib/geometry/conditioning.h"
#include "calib/geometry/homography.h"
#include "calib/geometry/unobservable.h"

namespace ptzcal::calib {
namespace internal {

Eigen::Matrix3d ConditioningTransform(const ImageSize& size) {
  const double s = 0.5 * (size.width + size.height);
  const Eigen::Vector2d c = size.Centre();
  Eigen::Matrix3d t;
  t << 1.0 / s, 0.0, -c.x() / s, 0.0, 1.0 / s, -c.y() / s, 0.0, 0.0, 1.0;
  return t;
}

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

}  // namespace internal
namespace {

// k_u, k_v (conditioned units) of the upper Cholesky factor of the conic with entries a.
std::optional<Eigen::Vector2d> FocalsOf(const Eigen::Matrix<double, 6, 1>& a) {
  Eigen::Matrix3d c;
  c << a(0), a(1), a(2), a(1), a(3), a(4), a(2), a(4), a(5);
  auto k = UpperCholesky(c);
  if (!k) return std::nullopt;
  return Eigen::Vector2d((*k)(0, 0), (*k)(1, 1));
}

// First-order perturbation of the null vector of X (X a = 0, |a| = 1): da = -sum_{i<6} v_i
// (u_i^T dX a) / s_i. With the components u_i^T dX a of variance sigma^2 each, the variance of
// k along v_i is (dk/da . v_i)^2 sigma^2 / s_i^2; sigma^2 is estimated by s_6^2 / dof.
double FocalRelSigma(const Eigen::Matrix<double, 6, 1>& sv, const Eigen::Matrix<double, 6, 6>& v,
                     const Eigen::Vector2d& focals, double dof) {
  const double noise = sv(5) / std::sqrt(dof);
  constexpr double kStep = 1e-7;  // |a| = 1: central differences, well inside the PD cone
  Eigen::Vector2d var = Eigen::Vector2d::Zero();
  for (int i = 0; i < 5; ++i) {
    const Eigen::Matrix<double, 6, 1> dir = v.col(i);
    const auto plus = FocalsOf(v.col(5) + kStep * dir);
    const auto minus = FocalsOf(v.col(5) - kStep * dir);
    // Leaving the positive-definite cone within 1e-7 of a: the focal is not determined.
    if (!plus || !minus) return std::numeric_limits<double>::infinity();
    const Eigen::Vector2d grad = (*plus - *minus) / (2.0 * kStep);
    var += (grad * (noise / sv(i))).cwiseAbs2();
  }
  return std::max(std::sqrt(var(0)) / focals(0), std::sqrt(var(1)) / focals(1));
}

}  // namespace

Result<Eigen::Matrix3d> UpperCholesky(const Eigen::Matrix3d& c_in) {
  if (!c_in.allFinite()) return MakeError(Errc::kNonFinite, "the conic has a non-finite entry");
  Eigen::Matrix3d c = 0.5 * (c_in + c_in.transpose());
  if (c.trace() < 0.0) c = -c;
  // With J the exchange matrix, J C J = L L^T (lower L) gives C = (J L J)(J L J)^T, and J L J is
  // upper triangular: the factor Hartley Section 6 asks for.
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  j(0, 2) = j(1, 1) = j(2, 0) = 1.0;
  const Eigen::LLT<Eigen::Matrix3d> llt(j * c * j);
  if (llt.info() != Eigen::Success)
    return MakeError(Errc::kNotPositiveDefinite,
                     "K K^T is not positive definite: no real calibration matrix fits (gross noise "
                     "or outliers in the homographies)");
  const Eigen::Matrix3d l = llt.matrixL();
  Eigen::Matrix3d k = j * l * j;
  for (int i = 0; i < 3; ++i)
    if (!(k(i, i) > 0.0) || !std::isfinite(k(i, i)))
      return MakeError(Errc::kNotPositiveDefinite, "K K^T is only semi-definite");
  return Eigen::Matrix3d(k / k(2, 2));
}

double ConjugateRotationAngleDeg(const Eigen::Matrix3d& h) {
  auto p = NormalizeDeterminant(h);
  if (!p) return 0.0;
  const double c = std::clamp(0.5 * (p->trace() - 1.0), -1.0, 1.0);
  return RadToDeg(std::acos(c));
}

Result<RotatingCalibration> CalibrateRotatingLinear(std::span<const Eigen::Matrix3d> h_from_ref,
                                                    const RotatingLinearOptions& options) {
  if (options.image_size.width <= 0 || options.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  const int n = static_cast<int>(h_from_ref.size());
  if (n < 2)
    return MakeError(Errc::kTooFewPoints,
                     "Hartley's constant-K method needs at least 2 homographies (3 views), got " +
                         std::to_string(n));
  const Eigen::Matrix3d t = internal::ConditioningTransform(options.image_size);
  const Eigen::Matrix3d t_inv = t.inverse();

  std::vector<Eigen::Matrix3d> pc(n);  // conditioned, det 1
  int rotating = 0;
  for (int j = 0; j < n; ++j) {
    auto p = NormalizeDeterminant(h_from_ref[j]);
    if (!p)
      return MakeError(p.error().code, "homography " + std::to_string(j) + ": " + p.error().message);
    pc[j] = t * (*p) * t_inv;
    if (ConjugateRotationAngleDeg(pc[j]) >= options.min_rotation_deg) ++rotating;
  }
  if (rotating == 0)
    return MakeError(Errc::kDegenerateMotion,
                     "no view is rotated with respect to the reference (identical frames): K is "
                     "unobservable");

  // Unknowns a = (C00, C01, C02, C11, C12, C22); the columns are P E_k - E_k P^-T.
  static constexpr int kIdx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  Eigen::MatrixXd x(9 * rotating, 6);
  int row = 0;
  for (int j = 0; j < n; ++j) {
    if (ConjugateRotationAngleDeg(pc[j]) < options.min_rotation_deg) continue;
    const Eigen::Matrix3d q = pc[j].inverse().transpose();
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix3d e = Eigen::Matrix3d::Zero();
      e(kIdx[k][0], kIdx[k][1]) = 1.0;
      e(kIdx[k][1], kIdx[k][0]) = 1.0;
      const Eigen::Matrix3d m = pc[j] * e - e * q;
      x.block<9, 1>(row, k) = Eigen::Map<const Eigen::Matrix<double, 9, 1>>(m.data());
    }
    row += 9;
  }
  Eigen::Matrix<double, 6, 6> r;
  if (x.rows() >= 6) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(x);
    r = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
  } else {
    r.setZero();
    r.topRows(x.rows()) = x;
  }
  const Eigen::JacobiSVD<Eigen::Matrix<double, 6, 6>> svd(r, Eigen::ComputeFullV);
  const auto sv = svd.singularValues();
  if (!(sv(0) > 0.0) || !sv.allFinite())
    return MakeError(Errc::kDegenerateMotion, "the linear system for K K^T is zero");
  if (sv(4) <= options.min_rank_ratio * sv(0))
    return MakeError(Errc::kDegenerateMotion,
                     "the linear system for K K^T has a two-dimensional solution space: all "
                     "rotations share one axis (or only one view rotates); use a two-view method "
                     "with a zero-skew or square-pixel constraint (Hartley Section 11)");
  const Eigen::Matrix<double, 6, 1> a = svd.matrixV().col(5);
  Eigen::Matrix3d c;
  c << a(0), a(1), a(2), a(1), a(3), a(4), a(2), a(4), a(5);
  auto kc = UpperCholesky(c);
  if (!kc) return std::unexpected(kc.error());

  RotatingCalibration out;
  const Eigen::Matrix3d k = t_inv * (*kc);
  out.intrinsics = Intrinsics::FromK(k / k(2, 2));
  if (!out.intrinsics.IsFinite())
    return MakeError(Errc::kNonFinite, "the calibration matrix is not finite");
  out.singular_value_ratio = sv(5) / sv(4);
  out.condition_number = sv(0) / sv(4);
  const Eigen::Vector2d focals((*kc)(0, 0), (*kc)(1, 1));
  out.focal_rel_sigma = FocalRelSigma(sv, svd.matrixV(), focals, 5.0 * rotating - 5.0);
  if (out.focal_rel_sigma >= options.max_focal_rel_sigma) {
    // Section 12: the rotations are too close to the principal axis for the data to fix the
    // scale of K diag(alpha, alpha, 1); the principal point and k_u / k_v remain determined.
    out.unobservable = {std::string(unobservable::kFocal), std::string(unobservable::kFx),
                        std::string(unobservable::kFy), std::string(unobservable::kSkew)};
  }
  out.ref_from_cam.push_back(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d kc_inv = kc->inverse();
  double res_sq = 0.0;
  for (int j = 0; j < n; ++j) {
    const Eigen::Matrix3d cam_from_ref = kc_inv * pc[j] * (*kc);
    const Eigen::Matrix3d rot = internal::NearestRotation(cam_from_ref);
    res_sq += (cam_from_ref - rot).squaredNorm();
    out.ref_from_cam.push_back(rot.transpose());
  }
  out.rotation_residual = std::sqrt(res_sq / n);
  return out;
}

}  // namespace ptzcal::calib
