#include "calib/vision/homography_fit.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <vector>

#ifdef PTZCAL_VISION_HAVE_GEOMETRY
#include "calib/geometry/homography.h"
#endif

namespace ptzcal::calib::vision {
#ifndef PTZCAL_VISION_HAVE_GEOMETRY
namespace {

// Isotropic normalisation (Hartley-Zisserman): centroid to the origin, mean distance sqrt(2).
Eigen::Matrix3d Normalizer(const std::vector<Eigen::Vector2d>& pts) {
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  double mean_dist = 0.0;
  for (const auto& p : pts) mean_dist += (p - c).norm();
  mean_dist /= static_cast<double>(pts.size());
  const double s = mean_dist > 0.0 ? std::sqrt(2.0) / mean_dist : 1.0;
  Eigen::Matrix3d t;
  t << s, 0, -s * c.x(), 0, s, -s * c.y(), 0, 0, 1;
  return t;
}

// Solves b_i ~ G a_i (homogeneous 3-vectors) by the DLT; returns G with |G|_F = 1.
Result<Eigen::Matrix3d> SolveDlt(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  const int n = static_cast<int>(a.size());
  Eigen::Matrix<double, Eigen::Dynamic, 9> m(std::max(2 * n, 9), 9);
  m.setZero();
  for (int i = 0; i < n; ++i) {
    const Eigen::RowVector3d x = a[static_cast<size_t>(i)].transpose();
    const Eigen::Vector3d& y = b[static_cast<size_t>(i)];
    m.block<1, 3>(2 * i, 3) = -y.z() * x;
    m.block<1, 3>(2 * i, 6) = y.y() * x;
    m.block<1, 3>(2 * i + 1, 0) = y.z() * x;
    m.block<1, 3>(2 * i + 1, 6) = -y.x() * x;
  }
  Eigen::JacobiSVD<Eigen::Matrix<double, Eigen::Dynamic, 9>> svd(m, Eigen::ComputeFullV);
  const auto& sv = svd.singularValues();
  // A second (near) null direction means the correspondences do not fix G.
  if (!(sv(7) > 1e-10 * sv(0)))
    return MakeError(Errc::kDegenerateInput, "homography: rank-deficient system (collinear or coincident data)");
  const Eigen::Matrix<double, 9, 1> h = svd.matrixV().col(8);
  Eigen::Matrix3d g;
  g << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  return g;
}

Result<Eigen::Matrix3d> NormalizeDet(const Eigen::Matrix3d& h) {
  const double det = h.determinant();
  if (!std::isfinite(det) || std::abs(det) < 1e-14 * std::pow(h.norm(), 3))
    return MakeError(Errc::kDegenerateInput, "homography: singular estimate");
  return Eigen::Matrix3d(h / std::cbrt(det));
}

}  // namespace
#endif

Result<Eigen::Matrix3d> FitHomography(std::span<const Eigen::Vector4d> pairs) {
#ifdef PTZCAL_VISION_HAVE_GEOMETRY
  return HomographyFromPoints(pairs);
#else
  if (pairs.size() < 4) return MakeError(Errc::kTooFewPoints, "homography: needs at least 4 pairs");
  std::vector<Eigen::Vector2d> p0, p1;
  for (const auto& r : pairs) {
    if (!r.allFinite()) return MakeError(Errc::kNonFinite, "homography: non-finite pair");
    p0.emplace_back(r(0), r(1));
    p1.emplace_back(r(2), r(3));
  }
  const Eigen::Matrix3d t0 = Normalizer(p0);
  const Eigen::Matrix3d t1 = Normalizer(p1);
  std::vector<Eigen::Vector3d> a, b;
  for (size_t i = 0; i < pairs.size(); ++i) {
    a.push_back(t0 * p0[i].homogeneous());
    b.push_back(t1 * p1[i].homogeneous());
  }
  auto g = SolveDlt(a, b);
  if (!g) return std::unexpected(g.error());
  return NormalizeDet(t1.inverse() * *g * t0);
#endif
}

Result<Eigen::Matrix3d> FitHomographyFromLines(std::span<const LineCorrespondence> lines) {
  if (lines.size() < 4) return MakeError(Errc::kTooFewPoints, "homography: needs at least 4 lines");
  for (const auto& l : lines)
    if (!l.l0.allFinite() || !l.l1.allFinite()) return MakeError(Errc::kNonFinite, "homography: non-finite line");
#ifdef PTZCAL_VISION_HAVE_GEOMETRY
  std::vector<LinePair> lp;
  for (const auto& l : lines) lp.push_back({l.l0, l.l1});
  return HomographyFromLines(lp);
#else
  // Normalise with the points of each line nearest the origin, then solve l1' ~ G l0' with
  // G = H'^-T (lines map by the inverse transpose).
  std::vector<Eigen::Vector2d> p0, p1;
  for (const auto& l : lines) {
    const double n0 = l.l0.head<2>().squaredNorm();
    const double n1 = l.l1.head<2>().squaredNorm();
    if (n0 <= 0.0 || n1 <= 0.0) return MakeError(Errc::kDegenerateInput, "homography: line at infinity");
    p0.push_back(-l.l0.z() * l.l0.head<2>() / n0);
    p1.push_back(-l.l1.z() * l.l1.head<2>() / n1);
  }
  const Eigen::Matrix3d t0 = Normalizer(p0);
  const Eigen::Matrix3d t1 = Normalizer(p1);
  std::vector<Eigen::Vector3d> a, b;
  const Eigen::Matrix3d t0_inv = t0.inverse();
  const Eigen::Matrix3d t1_inv = t1.inverse();
  for (const auto& l : lines) {
    a.push_back((t0_inv.transpose() * l.l0).normalized());
    b.push_back((t1_inv.transpose() * l.l1).normalized());
  }
  auto g = SolveDlt(a, b);
  if (!g) return std::unexpected(g.error());
  if (std::abs(g->determinant()) < 1e-14) return MakeError(Errc::kDegenerateInput, "homography: singular estimate");
  const Eigen::Matrix3d g_inv = g->inverse();
  const Eigen::Matrix3d h_norm = g_inv.transpose();
  return NormalizeDet(t1.inverse() * h_norm * t0);
#endif
}

double TransferError(const Eigen::Matrix3d& h, const Eigen::Vector4d& pair) {
  const Eigen::Vector3d x = h * Eigen::Vector3d(pair(0), pair(1), 1.0);
  if (std::abs(x.z()) < 1e-300) return std::numeric_limits<double>::infinity();
  const double du = x.x() / x.z() - pair(2);
  const double dv = x.y() / x.z() - pair(3);
  const double e = std::hypot(du, dv);
  return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
}

}  // namespace ptzcal::calib::vision
