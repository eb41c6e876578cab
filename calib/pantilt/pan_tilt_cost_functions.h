// Ceres residuals of the Kim-Hong refinement (H. Kim, K.S. Hong, "Practical self-calibration of
// pan-tilt cameras", Section 3, eqs 18-20), templated for automatic differentiation. Exposed so
// that tests can check their derivatives; pan_tilt_refine.h is the interface to use.
//
// Parameter blocks (order fixed here, used everywhere):
//   log_f0[1]          log of the reference focal length (px); the log keeps f > 0 and makes
//                      the nearly flat direction of a small rotation well scaled.
//   frame[3]           (log fk, angle_1, angle_2): (alpha, beta) for Kim-Hong eq 11,
//                      (pan, tilt) for the physical head; radians.
//   point[2]           (two-sided only) the true reference point, centred px.
// All image coordinates are centred on the principal point.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "calib/core/rotation.h"
#include "calib/pantilt/pan_tilt_refine.h"

namespace ptzcal::calib::pantilt_internal {

// k_from_0 = diag(fk, fk, 1) * cam_k_from_ref * diag(1/f0, 1/f0, 1).
template <typename T>
Eigen::Matrix<T, 3, 3> Homography(const T* log_f0, const T* frame, PanTiltComposition c) {
  using std::exp;
  const T f0 = exp(log_f0[0]);
  const T fk = exp(frame[0]);
  Eigen::Matrix<T, 3, 3> r;
  if (c == PanTiltComposition::kKimHong) {
    r = RotY<T>(-frame[2]) * RotX<T>(-frame[1]);  // eq 11
  } else {
    r = (RotY<T>(frame[1]) * RotX<T>(frame[2])).transpose();  // ref_from_cam^T
  }
  r.row(0) *= fk;
  r.row(1) *= fk;
  r.col(0) /= f0;
  r.col(1) /= f0;
  return r;
}

// Eq 18: u_k - H u_0, noise in image k only.
struct OneSidedPointCost {
  OneSidedPointCost(const Eigen::Vector2d& u0, const Eigen::Vector2d& uk, PanTiltComposition c)
      : u0_(u0), uk_(uk), c_(c) {}
  template <typename T>
  bool operator()(const T* log_f0, const T* frame, T* residual) const {
    const Eigen::Matrix<T, 3, 3> h = Homography(log_f0, frame, c_);
    const Eigen::Matrix<T, 3, 1> p = h * Eigen::Matrix<T, 3, 1>(T(u0_.x()), T(u0_.y()), T(1.0));
    if (p.z() == T(0.0)) return false;
    residual[0] = T(uk_.x()) - p.x() / p.z();
    residual[1] = T(uk_.y()) - p.y() / p.z();
    return true;
  }
  Eigen::Vector2d u0_, uk_;
  PanTiltComposition c_;
};

// Hartley Section 5.3: (u_0 - x, u_k - H x) with x a free reference point.
struct TwoSidedPointCost {
  TwoSidedPointCost(const Eigen::Vector2d& u0, const Eigen::Vector2d& uk, PanTiltComposition c)
      : u0_(u0), uk_(uk), c_(c) {}
  template <typename T>
  bool operator()(const T* log_f0, const T* frame, const T* x, T* residual) const {
    const Eigen::Matrix<T, 3, 3> h = Homography(log_f0, frame, c_);
    const Eigen::Matrix<T, 3, 1> p = h * Eigen::Matrix<T, 3, 1>(x[0], x[1], T(1.0));
    if (p.z() == T(0.0)) return false;
    residual[0] = T(u0_.x()) - x[0];
    residual[1] = T(u0_.y()) - x[1];
    residual[2] = T(uk_.x()) - p.x() / p.z();
    residual[3] = T(uk_.y()) - p.y() / p.z();
    return true;
  }
  Eigen::Vector2d u0_, uk_;
  PanTiltComposition c_;
};

// Eq 20 with the square-root normaliser: sqrt((l.e1)^2 + (l.e2)^2) / sqrt(l1^2 + l2^2). A tiny
// constant under the outer root keeps the derivative finite at an exact fit (1e-12 px).
template <typename T>
T SegmentLineDistance(const Eigen::Matrix<T, 3, 1>& l, const Eigen::Vector4d& seg) {
  using std::sqrt;
  const T a = l.x() * T(seg(0)) + l.y() * T(seg(1)) + l.z();
  const T b = l.x() * T(seg(2)) + l.y() * T(seg(3)) + l.z();
  const T n2 = l.x() * l.x() + l.y() * l.y();
  return sqrt((a * a + b * b) / n2 + T(1e-24));
}

// Eq 19 for one segment pair: (d(l_k, H^-T l_0) + d(l_0, H^T l_k)) / 2. H^-T is taken as the
// cofactor matrix of H (H^-T up to scale), which d does not see.
struct SegmentCost {
  SegmentCost(const Eigen::Vector4d& seg0, const Eigen::Vector4d& segk, PanTiltComposition c)
      : seg0_(seg0), segk_(segk), c_(c) {
    l0_ = Eigen::Vector3d(seg0(0), seg0(1), 1.0).cross(Eigen::Vector3d(seg0(2), seg0(3), 1.0));
    lk_ = Eigen::Vector3d(segk(0), segk(1), 1.0).cross(Eigen::Vector3d(segk(2), segk(3), 1.0));
  }
  template <typename T>
  bool operator()(const T* log_f0, const T* frame, T* residual) const {
    const Eigen::Matrix<T, 3, 3> h = Homography(log_f0, frame, c_);
    Eigen::Matrix<T, 3, 3> cof;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
        cof(i, j) = h(i1, j1) * h(i2, j2) - h(i1, j2) * h(i2, j1);
      }
    const Eigen::Matrix<T, 3, 1> l0_in_k = cof * l0_.cast<T>();
    const Eigen::Matrix<T, 3, 1> lk_in_0 = h.transpose() * lk_.cast<T>();
    if (l0_in_k.template head<2>().squaredNorm() == T(0.0) ||
        lk_in_0.template head<2>().squaredNorm() == T(0.0))
      return false;
    residual[0] = T(0.5) * (SegmentLineDistance(l0_in_k, segk_) + SegmentLineDistance(lk_in_0, seg0_));
    return true;
  }
  Eigen::Vector4d seg0_, segk_;
  Eigen::Vector3d l0_, lk_;
  PanTiltComposition c_;
};

}  // namespace ptzcal::calib::pantilt_internal
