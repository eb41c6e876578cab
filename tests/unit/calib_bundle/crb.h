// Cramer-Rao bound of the focal length for the rotating-camera ML problem with square pixels and
// zero skew (free: f, cx, cy, the rotations of every non-reference frame, one unit ray per point),
// computed from the Fisher information J^T J / sigma^2 at the true parameters. Written
// independently of the library's covariance code: its own projection, a dense Jacobian by central
// differences, a dense inverse. Shared by the statistics test and the bench harness.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "calib/bundle/bundle_scenes.h"

namespace ptzcal::calib::testing {

struct CrbParams {
  double f = 0.0, cx = 0.0, cy = 0.0;
  std::vector<Eigen::Vector3d> omega;  // per frame, rotation increment (frame 0 unused)
  std::vector<Eigen::Vector2d> delta;  // per ray, tangent increment
};

inline Eigen::Vector2d CrbProject(const BundleScene& s, const CrbParams& p, int frame, int point) {
  Eigen::Matrix3d r = s.ref_from_cam[frame];
  const Eigen::Vector3d w = p.omega[frame];
  if (w.norm() > 0.0) r = r * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  const Eigen::Vector3d ray0 = s.rays[point];
  const Eigen::Vector3d t1 = ray0.unitOrthogonal();
  const Eigen::Vector3d t2 = ray0.cross(t1);
  const Eigen::Vector3d ray = (ray0 + p.delta[point].x() * t1 + p.delta[point].y() * t2).normalized();
  const Eigen::Vector3d c = r.transpose() * ray;
  return {p.f * c.x() / c.z() + p.cx, p.f * c.y() / c.z() + p.cy};
}

// Standard deviation bound of f for noise sigma_px on each coordinate.
inline double FocalCramerRaoBound(const BundleScene& s, double sigma_px) {
  const int nf = static_cast<int>(s.ref_from_cam.size());
  const int np = static_cast<int>(s.rays.size());
  const int n = 3 + 3 * (nf - 1) + 2 * np;
  const int m = 2 * static_cast<int>(s.observations.size());
  CrbParams truth;
  truth.f = s.groups[0].intrinsics.fx;
  truth.cx = s.groups[0].intrinsics.cx;
  truth.cy = s.groups[0].intrinsics.cy;
  truth.omega.assign(nf, Eigen::Vector3d::Zero());
  truth.delta.assign(np, Eigen::Vector2d::Zero());
  auto coord = [&](CrbParams& p, int j) -> double& {
    if (j == 0) return p.f;
    if (j == 1) return p.cx;
    if (j == 2) return p.cy;
    j -= 3;
    if (j < 3 * (nf - 1)) return p.omega[1 + j / 3](j % 3);
    j -= 3 * (nf - 1);
    return p.delta[j / 2](j % 2);
  };
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(m, n);
  for (int j = 0; j < n; ++j) {
    const double h = j < 3 ? 1e-3 : 1e-6;
    CrbParams plus = truth, minus = truth;
    coord(plus, j) += h;
    coord(minus, j) -= h;
    for (size_t k = 0; k < s.observations.size(); ++k) {
      const auto& ob = s.observations[k];
      // Only the parameters this observation depends on are non-zero; evaluating all is simpler.
      const Eigen::Vector2d d = (CrbProject(s, plus, ob.frame, ob.point) - CrbProject(s, minus, ob.frame, ob.point)) / (2 * h);
      jac(2 * k, j) = d.x();
      jac(2 * k + 1, j) = d.y();
    }
  }
  const Eigen::MatrixXd fisher = jac.transpose() * jac / (sigma_px * sigma_px);
  const Eigen::MatrixXd cov = fisher.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  return std::sqrt(cov(0, 0));
}

}  // namespace ptzcal::calib::testing
