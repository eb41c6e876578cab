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

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// Unknowns a = (C00, C01, C02, C11, C12, C22).
constexpr int kIdx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};

Eigen::Matrix3d ConicOf(const Vector6d& a) {
  Eigen::Matrix3d c;
  c << a(0), a(1), a(2), a(1), a(3), a(4), a(2), a(4), a(5);
  return c;
}

// Eq 4 for one conditioned, det-1 P as P C - C P^-T = 0: nine equations, columns P E_k - E_k P^-T.
Eigen::Matrix<double, 9, 6> EquationBlock(const Eigen::Matrix3d& p) {
  const Eigen::Matrix3d q = p.inverse().transpose();
  Eigen::Matrix<double, 9, 6> block;
  for (int k = 0; k < 6; ++k) {
    Eigen::Matrix3d e = Eigen::Matrix3d::Zero();
    e(kIdx[k][0], kIdx[k][1]) = 1.0;
    e(kIdx[k][1], kIdx[k][0]) = 1.0;
    const Eigen::Matrix3d m = p * e - e * q;
    block.col(k) = Eigen::Map<const Vector9d>(m.data());
  }
  return block;
}

// Covariance of the nine residuals of EquationBlock(p) * a, from the covariance of vec(p):
// d(P C - C P^-T) = dP C + C P^-T dP^T P^-T, as its eigensystem.
Eigen::SelfAdjointEigenSolver<Matrix9d> EquationCovariance(const Eigen::Matrix3d& p,
                                                           const Matrix9d& cov_p, const Vector6d& a) {
  const Eigen::Matrix3d c = ConicOf(a);
  const Eigen::Matrix3d q = p.inverse().transpose();
  Matrix9d g;
  for (int col = 0; col < 3; ++col)
    for (int row = 0; row < 3; ++row) {
      Eigen::Matrix3d e = Eigen::Matrix3d::Zero();
      e(row, col) = 1.0;
      const Eigen::Matrix3d d = e * c + c * q * e.transpose() * q;
      g.col(3 * col + row) = Eigen::Map<const Vector9d>(d.data());
    }
  return Eigen::SelfAdjointEigenSolver<Matrix9d>(g * cov_p * g.transpose());
}

// The Mahalanobis weight of those residuals. Their noise spans 5 dimensions (8 of a det-1 P, less
// the 3 of K w K^-1 that leave C invariant): the pseudo-inverse there, with eigenvalues floored
// at `floor` so that an exact homography does not become a division by 0.
Matrix9d EquationWeight(const Eigen::SelfAdjointEigenSolver<Matrix9d>& es, double floor) {
  Matrix9d w = Matrix9d::Zero();
  for (int i = 4; i < 9; ++i)
    w += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() /
         std::max(es.eigenvalues()(i), floor);
  return w;
}

// k_u, k_v (conditioned units) of the upper Cholesky factor of the conic with entries a.
std::optional<Eigen::Vector2d> FocalsOf(const Vector6d& a) {
  auto k = UpperCholesky(ConicOf(a));
  if (!k) return std::nullopt;
  return Eigen::Vector2d((*k)(0, 0), (*k)(1, 1));
}

// First-order relative deviation of k_u, k_v from a covariance of the unit vector a given as
// independent components of standard deviation sd(i) along the unit directions dirs.col(i)
// (orthogonal to a).
double FocalRelSigma(const Vector6d& a, const Eigen::Matrix<double, 6, 5>& dirs,
                     const Eigen::Matrix<double, 5, 1>& sd, const Eigen::Vector2d& focals) {
  constexpr double kStep = 1e-7;  // |a| = 1: central differences, well inside the PD cone
  Eigen::Vector2d var = Eigen::Vector2d::Zero();
  for (int i = 0; i < 5; ++i) {
    const auto plus = FocalsOf(a + kStep * dirs.col(i));
    const auto minus = FocalsOf(a - kStep * dirs.col(i));
    // Leaving the positive-definite cone within 1e-7 of a: the focal is not determined.
    if (!plus || !minus || !std::isfinite(sd(i))) return std::numeric_limits<double>::infinity();
    const Eigen::Vector2d grad = (*plus - *minus) / (2.0 * kStep);
    var += (grad * sd(i)).cwiseAbs2();
  }
  return std::max(std::sqrt(var(0)) / focals(0), std::sqrt(var(1)) / focals(1));
}

// The unweighted system of the stacked blocks: its null vector and singular values.
struct LinearSolve {
  Vector6d a;
  Vector6d sv;
  Matrix6d v;
};

Result<LinearSolve> SolveStacked(const std::vector<Eigen::Matrix3d>& pc,
                                 const RotatingLinearOptions& options) {
  Eigen::MatrixXd x(9 * pc.size(), 6);
  for (size_t j = 0; j < pc.size(); ++j) x.block<9, 6>(9 * j, 0) = EquationBlock(pc[j]);
  Matrix6d r;
  if (x.rows() >= 6) {
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(x);
    r = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
  } else {
    r.setZero();
    r.topRows(x.rows()) = x;
  }
  const Eigen::JacobiSVD<Matrix6d> svd(r, Eigen::ComputeFullV);
  LinearSolve out{svd.matrixV().col(5), svd.singularValues(), svd.matrixV()};
  if (!(out.sv(0) > 0.0) || !out.sv.allFinite())
    return MakeError(Errc::kDegenerateMotion, "the linear system for K K^T is zero");
  if (out.sv(4) <= options.min_rank_ratio * out.sv(0))
    return MakeError(Errc::kDegenerateMotion,
                     "the linear system for K K^T has a two-dimensional solution space: all "
                     "rotations share one axis (or only one view rotates); use a two-view method "
                     "with a zero-skew or square-pixel constraint (Hartley Section 11)");
  return out;
}

// Section 6's isotropic sigma: components u_i^T dX a of variance s_6^2 / dof along v_i / s_i.
double UnweightedFocalRelSigma(const LinearSolve& ls, const Eigen::Vector2d& focals, double dof) {
  const double noise = ls.sv(5) / std::sqrt(dof);
  Eigen::Matrix<double, 5, 1> sd;
  for (int i = 0; i < 5; ++i) sd(i) = noise / ls.sv(i);
  return FocalRelSigma(ls.a, ls.v.leftCols<5>(), sd, focals);
}

// K from the conic, the rotations of the views (pc_from_ref[j]: conditioned, det 1, view j + 1)
// and the unobservable list.
Result<RotatingCalibration> Finish(const Vector6d& a, const Eigen::Matrix3d& t_inv,
                                   const std::vector<Eigen::Matrix3d>& pc_from_ref) {
  auto kc = UpperCholesky(ConicOf(a));
  if (!kc) return std::unexpected(kc.error());
  RotatingCalibration out;
  const Eigen::Matrix3d k = t_inv * (*kc);
  out.intrinsics = Intrinsics::FromK(k / k(2, 2));
  if (!out.intrinsics.IsFinite())
    return MakeError(Errc::kNonFinite, "the calibration matrix is not finite");
  out.ref_from_cam.push_back(Eigen::Matrix3d::Identity());
  const Eigen::Matrix3d kc_inv = kc->inverse();
  double res_sq = 0.0;
  for (const Eigen::Matrix3d& p : pc_from_ref) {
    const Eigen::Matrix3d cam_from_ref = kc_inv * p * (*kc);
    const Eigen::Matrix3d rot = internal::NearestRotation(cam_from_ref);
    res_sq += (cam_from_ref - rot).squaredNorm();
    out.ref_from_cam.push_back(rot.transpose());
  }
  out.rotation_residual = pc_from_ref.empty() ? 0.0 : std::sqrt(res_sq / pc_from_ref.size());
  return out;
}

void FlagIfUnobservable(const RotatingLinearOptions& options, RotatingCalibration* out) {
  if (out->focal_rel_sigma >= options.max_focal_rel_sigma) {
    // Section 12: the rotations are too close to the principal axis for the data to fix the
    // scale of K diag(alpha, alpha, 1); the principal point and k_u / k_v remain determined.
    out->unobservable = {std::string(unobservable::kFocal), std::string(unobservable::kFx),
                         std::string(unobservable::kFy), std::string(unobservable::kSkew)};
  }
}

Eigen::Vector2d ConditionedFocals(const Vector6d& a) {
  const auto f = FocalsOf(a);
  return f ? *f : Eigen::Vector2d::Zero();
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
  std::vector<Eigen::Matrix3d> moving;  // those rotated by at least min_rotation_deg
  for (int j = 0; j < n; ++j) {
    auto p = NormalizeDeterminant(h_from_ref[j]);
    if (!p)
      return MakeError(p.error().code, "homography " + std::to_string(j) + ": " + p.error().message);
    pc[j] = t * (*p) * t_inv;
    if (ConjugateRotationAngleDeg(pc[j]) >= options.min_rotation_deg) moving.push_back(pc[j]);
  }
  if (moving.empty())
    return MakeError(Errc::kDegenerateMotion,
                     "no view is rotated with respect to the reference (identical frames): K is "
                     "unobservable");

  auto ls = SolveStacked(moving, options);
  if (!ls) return std::unexpected(ls.error());
  auto out = Finish(ls->a, t_inv, pc);
  if (!out) return out;
  out->singular_value_ratio = ls->sv(5) / ls->sv(4);
  out->condition_number = ls->sv(0) / ls->sv(4);
  out->num_equation_sets = static_cast<int>(moving.size());
  out->focal_rel_sigma =
      UnweightedFocalRelSigma(*ls, ConditionedFocals(ls->a), 5.0 * moving.size() - 5.0);
  FlagIfUnobservable(options, &*out);
  return out;
}

Result<PairwiseHomography> FitPairwiseHomography(int from, int to,
                                                 std::span<const Eigen::Vector4d> pairs) {
  if (pairs.size() < kMinWeightedPairMatches)
    return MakeError(Errc::kTooFewPoints, "a weighted edge needs at least " +
                                              std::to_string(kMinWeightedPairMatches) +
                                              " matches, got " + std::to_string(pairs.size()));
  auto h = HomographyFromPoints(pairs);
  if (!h) return std::unexpected(h.error());
  auto cov = HomographyCovariance(*h, pairs);
  if (!cov) return std::unexpected(cov.error());
  return PairwiseHomography{from, to, *h, static_cast<int>(pairs.size()), *cov};
}

Result<RotatingCalibration> CalibrateRotatingWeighted(int num_images,
                                                      std::span<const PairwiseHomography> edges,
                                                      const RotatingLinearOptions& options) {
  if (options.image_size.width <= 0 || options.image_size.height <= 0)
    return MakeError(Errc::kInvalidArgument, "image size must be positive");
  if (num_images < 3)
    return MakeError(Errc::kTooFewPoints,
                     "Hartley's constant-K method needs at least 3 views, got " +
                         std::to_string(num_images));
  // The chain validates the edges (indices, self-links, finite and non-singular homographies) and
  // gives each view's transform from view 0, from which its rotation is read at the end.
  ChainOptions chain_options;
  chain_options.reference = 0;
  auto chain = ChainHomographies(num_images, edges, chain_options);
  if (!chain) return std::unexpected(chain.error());
  for (int v = 1; v < num_images; ++v)
    if (!chain->transforms[v])
      return MakeError(Errc::kTooFewPoints,
                       "view " + std::to_string(v) + " is not connected to view 0 by any homography");
  size_t with_cov = 0;
  for (size_t e = 0; e < edges.size(); ++e) {
    if (!edges[e].covariance) continue;
    if (!edges[e].covariance->allFinite())
      return MakeError(Errc::kNonFinite, "edge " + std::to_string(e) + ": non-finite covariance");
    ++with_cov;
  }
  if (with_cov != 0 && with_cov != edges.size())
    return MakeError(Errc::kInvalidArgument,
                     "either every homography carries a covariance or none does (" +
                         std::to_string(with_cov) + " of " + std::to_string(edges.size()) + ")");
  const bool weighted = with_cov != 0;
  const Eigen::Matrix3d t = internal::ConditioningTransform(options.image_size);
  const Eigen::Matrix3d t_inv = t.inverse();
  // vec(T P T^-1) = (T^-T kron T) vec(P).
  Matrix9d kron;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) kron.block<3, 3>(3 * i, 3 * j) = t_inv(j, i) * t;

  std::vector<Eigen::Matrix3d> pc;  // conditioned, det 1, rotating edges only
  std::vector<Matrix9d> cov;
  for (size_t e = 0; e < edges.size(); ++e) {
    auto p = NormalizeDeterminant(edges[e].to_from_from);
    if (!p)
      return MakeError(p.error().code, "homography " + std::to_string(e) + ": " + p.error().message);
    const Eigen::Matrix3d c = t * (*p) * t_inv;
    if (ConjugateRotationAngleDeg(c) < options.min_rotation_deg) continue;
    pc.push_back(c);
    if (weighted) cov.push_back(kron * (*edges[e].covariance) * kron.transpose());
  }
  if (pc.empty())
    return MakeError(Errc::kDegenerateMotion,
                     "no view is rotated with respect to another (identical frames): K is "
                     "unobservable");
  auto ls = SolveStacked(pc, options);
  if (!ls) return std::unexpected(ls.error());

  Vector6d a = ls->a;
  bool reweighted = false;
  Matrix6d normal = Matrix6d::Zero();
  double floor = 0.0;  // set from the first round's largest residual variance
  for (int it = 0; weighted && it < options.gls_iterations; ++it) {
    std::vector<Eigen::SelfAdjointEigenSolver<Matrix9d>> residual_cov;
    residual_cov.reserve(pc.size());
    for (size_t j = 0; j < pc.size(); ++j) residual_cov.push_back(EquationCovariance(pc[j], cov[j], a));
    if (it == 0) {
      double largest = 0.0;
      for (const auto& es : residual_cov) largest = std::max(largest, es.eigenvalues()(8));
      // All-zero covariances (exact data): every weight would be infinite; keep the exact solution.
      if (!(largest > 0.0)) break;
      floor = 1e-12 * largest;
    }
    normal.setZero();
    for (size_t j = 0; j < pc.size(); ++j) {
      const Eigen::Matrix<double, 9, 6> block = EquationBlock(pc[j]);
      normal += block.transpose() * EquationWeight(residual_cov[j], floor) * block;
    }
    const Eigen::SelfAdjointEigenSolver<Matrix6d> es(normal);
    Vector6d next = es.eigenvectors().col(0);
    if (next.dot(a) < 0.0) next = -next;
    const double change = (next - a).norm();
    a = next;
    reweighted = true;
    if (change < 1e-12) break;
  }

  std::vector<Eigen::Matrix3d> pc_from_ref;
  for (int v = 1; v < num_images; ++v) pc_from_ref.push_back(t * chain->transforms[v]->h_from_ref * t_inv);
  auto out = Finish(a, t_inv, pc_from_ref);
  if (!out) return out;
  out->singular_value_ratio = ls->sv(5) / ls->sv(4);
  out->condition_number = ls->sv(0) / ls->sv(4);
  out->num_equation_sets = static_cast<int>(pc.size());
  const Eigen::Vector2d focals = ConditionedFocals(a);
  if (reweighted) {
    // cov(a) = pseudo-inverse of the weighted normal matrix off the solution direction.
    const Eigen::SelfAdjointEigenSolver<Matrix6d> es(normal);
    Eigen::Matrix<double, 5, 1> sd;
    for (int i = 0; i < 5; ++i) {
      const double l = es.eigenvalues()(i + 1);
      sd(i) = l > 0.0 ? 1.0 / std::sqrt(l) : std::numeric_limits<double>::infinity();
    }
    out->focal_rel_sigma = FocalRelSigma(a, es.eigenvectors().rightCols<5>(), sd, focals);
  } else {
    out->focal_rel_sigma = UnweightedFocalRelSigma(*ls, focals, 5.0 * pc.size() - 5.0);
  }
  FlagIfUnobservable(options, &*out);
  return out;
}

}  // namespace ptzcal::calib
