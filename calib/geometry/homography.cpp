#include "calib/geometry/homography.h"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace ptzcal::calib {
namespace {

// Relative thresholds in normalised coordinates (points at mean distance sqrt(2) from their
// centroid, lines with unit normal): far below any real configuration, far above round-off.
// The rank tests see squared singular values (scatter / normal matrices), so a singular-value
// ratio of 1e-7 is an eigenvalue ratio of 1e-14, still two decades above double round-off.
constexpr double kCollinearTol = 1e-9;  // |det| of three unit vectors (minimal sets)
constexpr double kSingularValueRatioTol = 1e-7;
constexpr double kEigenRatioTol = kSingularValueRatioTol * kSingularValueRatioTol;


// Hartley-Zisserman isotropic normalisation: centroid to the origin, mean distance sqrt(2).
// Returns false when the points all coincide.
bool IsotropicNormalisation(const std::vector<Eigen::Vector2d>& pts, Eigen::Matrix3d* t) {
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const auto& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  double mean_dist = 0.0;
  for (const auto& p : pts) mean_dist += (p - centroid).norm();
  mean_dist /= static_cast<double>(pts.size());
  const double scale_ref = std::max(centroid.norm(), 1.0);
  if (!(mean_dist > 1e-12 * scale_ref)) return false;
  const double s = std::sqrt(2.0) / mean_dist;
  *t << s, 0.0, -s * centroid.x(), 0.0, s, -s * centroid.y(), 0.0, 0.0, 1.0;
  return true;
}

// Degeneracy of a set of homogeneous 3-vectors (points, or lines in the dual plane): all on one
// line (rank < 3), or, for a minimal set of four, any three dependent. The rank test runs on the
// 3x3 scatter matrix (eigenvalues are squared singular values, hence the squared tolerance).
std::optional<std::string> CheckGeneralPosition(const std::vector<Eigen::Vector3d>& v,
                                                const char* what, const char* dependent) {
  const int n = static_cast<int>(v.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u = v[i].normalized();
    scatter.selfadjointView<Eigen::Lower>().rankUpdate(u);
  }
  const Eigen::Vector3d ev =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter.selfadjointView<Eigen::Lower>(),
                                                     Eigen::EigenvaluesOnly)
          .eigenvalues();  // ascending
  if (ev(0) <= kEigenRatioTol * ev(2))
    return std::string("all ") + what + " are " + dependent;
  if (n == 4) {
    for (int a = 0; a < 4; ++a)
      for (int b = a + 1; b < 4; ++b)
        for (int c = b + 1; c < 4; ++c) {
          Eigen::Matrix3d t;
          t << v[a].normalized(), v[b].normalized(), v[c].normalized();
          if (std::abs(t.determinant()) <= kCollinearTol)
            return std::string("three of the four ") + what + " (" + std::to_string(a) + ", " +
                   std::to_string(b) + ", " + std::to_string(c) + ") are " + dependent +
                   " or coincide";
        }
  }
  return std::nullopt;
}

using DltMatrix = Eigen::Matrix<double, Eigen::Dynamic, 9>;

// Null vector of the homogeneous DLT system A h = 0 as a 3x3 matrix (row-major); error when the
// null space is not one-dimensional.
//   >= 5 pairs: a QR reduces the tall A to its 9x9 triangular factor R (same singular values);
//   the eigenvectors of R^T R give a first estimate and the rank test, and two steps of inverse
//   iteration with R itself (two triangular solves each) polish the null vector to the accuracy
//   of an SVD of A; the normal equations alone square the condition number and lose the 1e-9
//   accuracy on strongly perspective maps. Several times faster than a Jacobi SVD.
//   4 pairs: A is 8 x 9 and its kernel is exact (LU).
Result<Eigen::Matrix3d> NullVector9(const DltMatrix& a) {
  Eigen::Matrix<double, 9, 1> h;
  if (a.rows() < 9) {
    const Eigen::Matrix<double, 8, 9> a8 = a.topRows<8>();
    const Eigen::FullPivLU<Eigen::Matrix<double, 8, 9>> lu(a8);
    if (lu.rank() != 8)
      return MakeError(Errc::kDegenerateInput,
                       "the DLT system is rank-deficient: the correspondences do not fix a "
                       "homography");
    h = lu.kernel().col(0).normalized();
  } else {
    const Eigen::HouseholderQR<DltMatrix> qr(a);
    const Eigen::Matrix<double, 9, 9> r = qr.matrixQR().topRows<9>().triangularView<Eigen::Upper>();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> es(r.transpose() * r);
    if (es.info() != Eigen::Success || !es.eigenvalues().allFinite())
      return MakeError(Errc::kNonFinite, "the DLT system is not finite");
    const auto& ev = es.eigenvalues();  // ascending, squared singular values
    if (!(ev(8) > 0.0) || ev(1) <= kEigenRatioTol * ev(8))
      return MakeError(Errc::kDegenerateInput,
                       "the DLT system is rank-deficient (singular value ratio " +
                           std::to_string(ev(8) > 0.0 ? std::sqrt(std::max(0.0, ev(1)) / ev(8))
                                                      : 0.0) +
                           "): the correspondences do not fix a homography");
    h = es.eigenvectors().col(0);
    const auto upper = r.triangularView<Eigen::Upper>();
    for (int step = 0; step < 2; ++step) {
      Eigen::Matrix<double, 9, 1> x = upper.transpose().solve(h);
      x = upper.solve(x);
      const double norm = x.norm();
      if (!(norm > 0.0) || !std::isfinite(norm)) break;  // exact null vector already
      h = x / norm;
    }
  }
  Eigen::Matrix3d m;
  m << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return m;
}

}  // namespace

Result<Eigen::Matrix3d> NormalizeDeterminant(const Eigen::Matrix3d& h) {
  if (!h.allFinite()) return MakeError(Errc::kNonFinite, "homography has a non-finite entry");
  const double det = h.determinant();
  // Singular values rather than the determinant: a valid homography in pixel units can have
  // entries of 1e5 (translations) next to entries of 1e-7, and a tiny det relative to |h|^3.
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(h).singularValues();
  if (!(sv(0) > 0.0) || !(sv(2) > 1e-15 * sv(0)) || det == 0.0)
    return MakeError(Errc::kDegenerateInput,
                     "homography is singular (singular value ratio " +
                         std::to_string(sv(0) > 0.0 ? sv(2) / sv(0) : 0.0) + ")");
  return Eigen::Matrix3d(h / std::cbrt(det));
}

Result<Eigen::Matrix3d> HomographyFromPoints(std::span<const Eigen::Vector4d> pairs) {
  const int n = static_cast<int>(pairs.size());
  if (n < 4)
    return MakeError(Errc::kTooFewPoints,
                     "a homography needs at least 4 point pairs, got " + std::to_string(n));
  for (int i = 0; i < n; ++i)
    if (!pairs[i].allFinite())
      return MakeError(Errc::kNonFinite, "point pair " + std::to_string(i) + " is not finite");

  std::vector<Eigen::Vector2d> p0(n), p1(n);
  for (int i = 0; i < n; ++i) {
    p0[i] = pairs[i].head<2>();
    p1[i] = pairs[i].tail<2>();
  }
  Eigen::Matrix3d t0, t1;
  if (!IsotropicNormalisation(p0, &t0))
    return MakeError(Errc::kDegenerateInput, "all points of image 0 coincide");
  if (!IsotropicNormalisation(p1, &t1))
    return MakeError(Errc::kDegenerateInput, "all points of image 1 coincide");

  std::vector<Eigen::Vector3d> x0(n), x1(n);
  for (int i = 0; i < n; ++i) {
    x0[i] = t0 * p0[i].homogeneous();
    x1[i] = t1 * p1[i].homogeneous();
  }
  if (auto e = CheckGeneralPosition(x0, "points of image 0", "collinear"))
    return MakeError(Errc::kDegenerateInput, *e);
  if (auto e = CheckGeneralPosition(x1, "points of image 1", "collinear"))
    return MakeError(Errc::kDegenerateInput, *e);

  // x1 = (u', v', 1) ~ H x0:  h1.x0 - u' h3.x0 = 0,  h2.x0 - v' h3.x0 = 0.
  DltMatrix a = DltMatrix::Zero(2 * n, 9);
  for (int i = 0; i < n; ++i) {
    const Eigen::RowVector3d x = x0[i].transpose();
    const double u = x1[i].x(), v = x1[i].y();
    a.block<1, 3>(2 * i, 0) = x;
    a.block<1, 3>(2 * i, 6) = -u * x;
    a.block<1, 3>(2 * i + 1, 3) = x;
    a.block<1, 3>(2 * i + 1, 6) = -v * x;
  }
  auto hn = NullVector9(a);
  if (!hn) return std::unexpected(hn.error());
  return NormalizeDeterminant(t1.inverse() * (*hn) * t0);
}

Result<Eigen::Matrix3d> HomographyFromLines(std::span<const LinePair> pairs) {
  const int n = static_cast<int>(pairs.size());
  if (n < 4)
    return MakeError(Errc::kTooFewPoints,
                     "a homography needs at least 4 line pairs, got " + std::to_string(n));
  for (int i = 0; i < n; ++i) {
    if (!pairs[i].l0.allFinite() || !pairs[i].l1.allFinite())
      return MakeError(Errc::kNonFinite, "line pair " + std::to_string(i) + " is not finite");
    if (!(pairs[i].l0.head<2>().norm() > 1e-12 * pairs[i].l0.norm()) ||
        !(pairs[i].l1.head<2>().norm() > 1e-12 * pairs[i].l1.norm()))
      return MakeError(Errc::kDegenerateInput,
                       "line pair " + std::to_string(i) +
                           " has a line with a = b = 0 (zero, or the line at infinity)");
  }
  // Condition each image by the similarity that normalises the feet of the perpendiculars from the
  // pixel origin; lines transform as l' = T^-T l. A similarity keeps lines' normals unit-able.
  auto foot = [](const Eigen::Vector3d& l) {
    return Eigen::Vector2d(-l.z() * l.head<2>() / l.head<2>().squaredNorm());
  };
  std::vector<Eigen::Vector2d> f0(n), f1(n);
  for (int i = 0; i < n; ++i) {
    f0[i] = foot(pairs[i].l0);
    f1[i] = foot(pairs[i].l1);
  }
  Eigen::Matrix3d t0, t1;
  if (!IsotropicNormalisation(f0, &t0))
    return MakeError(Errc::kDegenerateInput, "all lines of image 0 coincide");
  if (!IsotropicNormalisation(f1, &t1))
    return MakeError(Errc::kDegenerateInput, "all lines of image 1 coincide");
  const Eigen::Matrix3d t0_it = t0.inverse().transpose();
  const Eigen::Matrix3d t1_it = t1.inverse().transpose();

  std::vector<Eigen::Vector3d> m0(n), m1(n);
  for (int i = 0; i < n; ++i) {
    m0[i] = t0_it * pairs[i].l0;
    m0[i] /= m0[i].head<2>().norm();
    m1[i] = t1_it * pairs[i].l1;
    m1[i] /= m1[i].head<2>().norm();
  }
  if (auto e = CheckGeneralPosition(m0, "lines of image 0", "concurrent"))
    return MakeError(Errc::kDegenerateInput, *e);
  if (auto e = CheckGeneralPosition(m1, "lines of image 1", "concurrent"))
    return MakeError(Errc::kDegenerateInput, *e);

  // l0 ~ H^T l1: the cross product m0 x (G m1) = 0 with G = Hn^T, all three rows (rank 2 each).
  // G entries g = vec_rowmajor(G), (G m1)_r = sum_c G(r,c) m1_c.
  DltMatrix a = DltMatrix::Zero(3 * n, 9);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& l = m0[i];
    const Eigen::RowVector3d y = m1[i].transpose();
    // (l x z)_0 = l1 z2 - l2 z1 ; (l x z)_1 = l2 z0 - l0 z2 ; (l x z)_2 = l0 z1 - l1 z0
    a.block<1, 3>(3 * i, 6) = l.y() * y;
    a.block<1, 3>(3 * i, 3) = -l.z() * y;
    a.block<1, 3>(3 * i + 1, 0) = l.z() * y;
    a.block<1, 3>(3 * i + 1, 6) = -l.x() * y;
    a.block<1, 3>(3 * i + 2, 3) = l.x() * y;
    a.block<1, 3>(3 * i + 2, 0) = -l.y() * y;
  }
  auto g = NullVector9(a);
  if (!g) return std::unexpected(g.error());
  // Normalised lines: m0 ~ G m1 with G = Hn^T, Hn = T1 H T0^-1 the homography of the conditioned
  // points (m = T^-T l). So H = T1^-1 G^T T0.
  return NormalizeDeterminant(t1.inverse() * g->transpose() * t0);
}

Result<Eigen::Matrix<double, 9, 9>> HomographyCovariance(const Eigen::Matrix3d& h_in,
                                                         std::span<const Eigen::Vector4d> pairs,
                                                         std::optional<double> sigma_px) {
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  using Vector9d = Eigen::Matrix<double, 9, 1>;
  const int n = static_cast<int>(pairs.size());
  const int min_pairs = sigma_px ? 4 : 5;
  if (n < min_pairs)
    return MakeError(Errc::kTooFewPoints, "a homography covariance needs at least " +
                                              std::to_string(min_pairs) + " point pairs, got " +
                                              std::to_string(n));
  if (sigma_px && !(std::isfinite(*sigma_px) && *sigma_px >= 0.0))
    return MakeError(Errc::kInvalidArgument, "sigma_px must be finite and >= 0");
  auto hn = NormalizeDeterminant(h_in);
  if (!hn) return std::unexpected(hn.error());
  const Eigen::Matrix3d& h = *hn;
  Matrix9d fisher = Matrix9d::Zero();
  double weighted_sq = 0.0;
  for (int i = 0; i < n; ++i) {
    if (!pairs[i].allFinite())
      return MakeError(Errc::kNonFinite, "point pair " + std::to_string(i) + " is not finite");
    const Eigen::Vector3d x = pairs[i].head<2>().homogeneous();
    const Eigen::Vector3d y = h * x;
    if (!(std::abs(y.z()) > 1e-12 * y.norm()))
      return MakeError(Errc::kDegenerateInput,
                       "point pair " + std::to_string(i) + " is mapped to infinity");
    const double w = y.z();
    Eigen::Matrix<double, 2, 3> dproj;
    dproj << 1.0 / w, 0.0, -y.x() / (w * w), 0.0, 1.0 / w, -y.y() / (w * w);
    // d(Hx)/d vec(H): column c*3+r (column-major) is e_r x_c.
    Eigen::Matrix<double, 2, 9> jh;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) jh.col(3 * c + r) = dproj.col(r) * x(c);
    const Eigen::Matrix2d b = dproj * h.leftCols<2>();
    const Eigen::Matrix2d s_inv = (Eigen::Matrix2d::Identity() + b * b.transpose()).inverse();
    fisher += jh.transpose() * s_inv * jh;
    const Eigen::Vector2d r = pairs[i].tail<2>() - y.head<2>() / w;
    weighted_sq += r.dot(s_inv * r);
  }
  const double var = sigma_px ? *sigma_px * *sigma_px : weighted_sq / (2.0 * n - 8.0);
  // The scale of H is not observed: vec(H) spans the null space; invert the other 8 directions.
  const Eigen::SelfAdjointEigenSolver<Matrix9d> es(fisher);
  const Eigen::Matrix<double, 9, 1> ev = es.eigenvalues();
  if (!(ev(8) > 0.0) || !(ev(1) > kEigenRatioTol * ev(8)))
    return MakeError(Errc::kDegenerateInput,
                     "the homography is not determined by these pairs (rank-deficient information)");
  Matrix9d cov = Matrix9d::Zero();
  for (int i = 1; i < 9; ++i) cov += es.eigenvectors().col(i) * es.eigenvectors().col(i).transpose() / ev(i);
  // det(H) = 1: d(H det^-1/3) = dH - H tr(H^-1 dH) / 3, which also removes the scale direction.
  const Eigen::Matrix3d h_inv_t = h.inverse().transpose();
  const Vector9d vh = Eigen::Map<const Vector9d>(h.data());
  const Vector9d vq = Eigen::Map<const Vector9d>(h_inv_t.data());
  const Matrix9d normalise = Matrix9d::Identity() - vh * vq.transpose() / 3.0;
  return Matrix9d(var * normalise * cov * normalise.transpose());
}

double TransferErrorSq(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair) {
  const Eigen::Vector3d x = h * pair.head<2>().homogeneous();
  if (!(std::abs(x.z()) > 1e-15 * x.norm())) return std::numeric_limits<double>::infinity();
  const double e = (x.head<2>() / x.z() - pair.tail<2>()).squaredNorm();
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

double SymmetricTransferErrorSq(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair) {
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(h);
  if (!lu.isInvertible()) return std::numeric_limits<double>::infinity();
  const Eigen::Vector4d swapped(pair(2), pair(3), pair(0), pair(1));
  return TransferErrorSq(h, pair) + TransferErrorSq(lu.inverse(), swapped);
}

double RmsTransferError(const Eigen::Matrix3d& h, std::span<const Eigen::Vector4d> pairs) {
  if (pairs.empty()) return 0.0;
  double sum = 0.0;
  for (const auto& p : pairs) sum += TransferErrorSq(h, p);
  return std::sqrt(sum / static_cast<double>(pairs.size()));
}

}  // namespace ptzcal::calib
