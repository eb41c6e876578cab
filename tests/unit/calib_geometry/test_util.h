// Random configurations shared by the calib_geometry tests: intrinsics and rotations in the
// ranges the closed forms are specified for (f 300-3000 px, rotations 1-30 deg).
#pragma once

#include <Eigen/Geometry>
#include <random>

#include "calib/core/camera_model.h"
#include "calib/core/rotation.h"

namespace ptzcal::calib::test {

inline double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

inline Eigen::Vector3d RandomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

// A rotation (cam_from_ref^T = ref_from_cam) through 1-30 deg about a random axis.
inline Eigen::Matrix3d RandomRotation(std::mt19937_64& rng, double min_deg = 1.0,
                                      double max_deg = 30.0) {
  return Eigen::AngleAxisd(DegToRad(Uniform(rng, min_deg, max_deg)), RandomUnit(rng))
      .toRotationMatrix();
}

// x_k ~ H x_0 for a camera rotating about its centre (rotation.h): H = K R^T K^-1.
inline Eigen::Matrix3d RotationHomography(const Intrinsics& k, const Eigen::Matrix3d& ref_from_cam) {
  return k.K() * ref_from_cam.transpose() * k.K().inverse();
}

inline double MaxRelError(const Intrinsics& got, const Intrinsics& want) {
  const double f = std::max(want.fx, want.fy);
  return std::max({std::abs(got.fx - want.fx) / want.fx, std::abs(got.fy - want.fy) / want.fy,
                   std::abs(got.cx - want.cx) / want.cx, std::abs(got.cy - want.cy) / want.cy,
                   std::abs(got.skew - want.skew) / f});
}

}  // namespace ptzcal::calib::test
